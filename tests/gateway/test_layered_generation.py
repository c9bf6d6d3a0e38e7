"""'A person waves while walking forward' end to end, in process: one layered
locomotion segment whose root and legs are the walk's and whose arms wave."""

from __future__ import annotations

import json

import numpy as np

from gateway.encoders import ENCODERS
from motioncore.rotations import quat_angle_between
from proto.v1.gateway import GenerateRequest

LAYERED = "a person waves while walking forward"
PLAIN = "a person walks forward"


def _generate(pipeline, story: str) -> tuple[dict, list[dict], np.ndarray, np.ndarray]:
    # a per-joint transition (the trained model mixes joints), so that legs compare exactly
    request = GenerateRequest(story=story, blend_method="inertialization")
    with pipeline.start(request) as generation:
        out = [json.loads(line) for line in b"".join(ENCODERS["ndjson"](generation)).splitlines()]
    assert out[-1]["type"] == "done", out[-1]
    frames = [f for m in out if m["type"] == "frames" for f in m["frames"]]
    picks = [m["pick"] for m in out if m["type"] == "pick"]
    return out[0]["plan"], picks, np.array([f["root"] for f in frames]), np.array([f["rotations"] for f in frames])


def test_waves_while_walking_forward_keeps_the_walk_below_and_waves_above(real_pipeline, motion_db) -> None:
    plan, picks, root, rot = _generate(real_pipeline, LAYERED)
    (seg,) = plan["segments"]
    assert seg["kind"] == "locomotion" and seg["layer"]["action"] == "wave-right-hand"
    assert picks and all(p["layer"] is not None and "wave" in p["layer"]["caption"] for p in picks)
    assert [p["layer"]["offset"] for p in picks] == [sum(q["clip"]["stop"] - q["clip"]["start"] for q in picks[:k])
                                                     for k in range(len(picks))]
    travelled = np.linalg.norm(root[-1, [0, 2]] - root[0, [0, 2]])
    assert travelled > 1.0  # the root path travels: it is a walk

    plain_plan, plain_picks, plain_root, plain_rot = _generate(real_pipeline, PLAIN)
    assert [p["clip"] for p in plain_picks] == [p["clip"] for p in picks]  # the same walk picked
    names = list(motion_db.skeleton.joint_names)
    legs = [j for j, n in enumerate(names) if n == "Hips" or any(k in n for k in ("Leg", "Foot", "Toes"))]
    arms = [j for j, n in enumerate(names) if "Arm" in n or "Hand" in n]
    np.testing.assert_allclose(root, plain_root, atol=1e-5)  # root and feet contacts: the walk's
    np.testing.assert_allclose(np.abs(np.sum(rot[:, legs] * plain_rot[:, legs], axis=-1)), 1.0, atol=1e-5)
    arm_deg = np.degrees(quat_angle_between(rot[:, arms], plain_rot[:, arms]))
    assert float(np.median(arm_deg.max(axis=1))) > 20.0  # the arms do something else than walking
