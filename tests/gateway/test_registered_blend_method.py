"""A transition method registered only in the blender's registry (transition_methods) is
offered and used by POST /v1/generate through the embedded pipeline."""

from __future__ import annotations

import numpy as np
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.settings import GatewaySettings
from services.blender.domain.transition_methods import TransitionMethod, register_method, unregister_method
from tests.blender.test_transition_methods import hold_target

SHORT = "He walks to the fountain. He waves his right hand for three seconds. Then he runs to the bench."


def test_generate_blends_with_a_registered_method(real_pipeline) -> None:
    calls: list[int] = []

    def fill(*args):
        calls.append(args[-1])
        return hold_target(*args)

    client = TestClient(create_app(GatewaySettings(), pipeline=real_pipeline))
    body = {"story": SHORT, "scene_name": "park", "format": "json", "blend_method": "hold_target"}
    assert client.post("/v1/generate", json=body).status_code == 422  # not registered yet
    register_method(TransitionMethod("hold_target", fill=fill))
    try:
        r = client.post("/v1/generate", json=body)
        assert r.status_code == 200, r.text
        result = r.json()
        assert calls and all(n >= 1 for n in calls)  # the toy filled the transitions
        assert result["synthesized_frames"] == sum(calls)
        other = client.post("/v1/generate", json={**body, "blend_method": "interpolation"}).json()
        assert len(other["frames"]) == len(result["frames"])
        # same picks, other transitions: the motion differs (around the junctions; the foot
        # lock and the chained contexts carry a difference a little beyond the filled frames)
        differ = [not np.allclose(a["rotations"], b["rotations"], atol=1e-4)
                  for a, b in zip(result["frames"], other["frames"], strict=True)]
        assert 0 < sum(differ) < len(differ) and not any(differ[:5])
    finally:
        unregister_method("hold_target")
