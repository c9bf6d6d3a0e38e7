"""A job without a scene is accepted and planned on the open floor, as POST /v1/generate
(issue 23 item 7); the request schema says so too."""

from __future__ import annotations

import jsonschema

from proto.v1.jobs import JobSpec
from tests.jobs.conftest import make_client


def test_the_job_schema_allows_no_scene_but_not_two():
    schema = JobSpec.model_json_schema()
    jsonschema.validate({"story": "A person bows."}, schema)
    jsonschema.validate({"story": "A person bows.", "scene_name": "park"}, schema)
    try:
        jsonschema.validate({"story": "A person bows.", "scene_name": "park", "scene": {"name": "x"}}, schema)
    except jsonschema.ValidationError:
        pass
    else:
        raise AssertionError("a job with both scene and scene_name passed the schema")
    assert JobSpec(story="A person bows.").scene is None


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
