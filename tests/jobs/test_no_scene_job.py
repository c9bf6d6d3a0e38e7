"""A job without a scene is accepted and planned on the open floor, as POST /v1/generate
plans it; the request schema allows it, the model refuses two scenes."""

from __future__ import annotations

import jsonschema
import pytest
from pydantic import ValidationError

from proto.v1.jobs import JobSpec
from proto.v1.open_floor import open_floor_scene
from tests.jobs.conftest import make_client


def test_the_job_schema_and_model_allow_no_scene_but_not_two():
    schema = JobSpec.model_json_schema()
    jsonschema.validate({"story": "A person bows."}, schema)
    jsonschema.validate({"story": "A person bows.", "scene_name": "park"}, schema)
    assert JobSpec(story="A person bows.").scene is None
    with pytest.raises(ValidationError, match="only one of"):
        JobSpec(story="A person bows.", scene_name="park", scene=open_floor_scene())


async def test_a_job_without_a_scene_is_accepted(gateway_env) -> None:
    async with make_client() as c:
        r = await c.post("/v1/jobs", json={"request": {"story": "He walks. He walks."}})
        assert r.status_code == 202, r.text
        created = r.json()
        assert created["created"] == [True] and created["jobs"][0]["status"] in ("queued", "running", "complete")
        status = await c.get(f"/v1/jobs/{created['jobs'][0]['id']}")
        assert status.status_code == 200, status.text
        r = await c.post("/v1/jobs", json={"request": {"story": "He walks.", "scene_name": "moon"}})
        assert r.status_code == 404 and r.json()["error"]["field"] == "request.scene_name"
