"""One validation path for POST /v1/jobs and POST /v1/generate.

A mistake found without planning is answered at submission, with the same status, type and
message as a direct generation, its field prefixed (`request.` or `batch[<i>].`); one found
when the story is planned (the scene's geometry, the motion's length) makes the job fail in
its worker, with the direct generation's type, message and field. The pipelines here have the
real scheduler (it checks scenes and plans stories) on the fake matcher and blender, so the
checks are the ones the service makes.
"""

from __future__ import annotations

import asyncio
import json
import math

import httpx
import pytest

from gateway.jobs import keys
from tests.gateway.fakes import SCENE
from tests.jobs.conftest import wait_for
from tests.jobs.factories import scheduler_pipeline

# the real scheduler loads spaCy on the first sentence its grammar reads (seconds on this
# machine): a job timeout of its own, above the fixture's 6 s
SCHEDULER_WORKER = {"STORYMOTION_WORKER_PIPELINE_FACTORY": "tests.jobs.factories:scheduler_pipeline",
                    "STORYMOTION_JOB_TIMEOUT_S": "60"}


def client() -> httpx.AsyncClient:
    from gateway.app import create_app

    app = create_app(pipeline=scheduler_pipeline())
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1", timeout=30)


def scene(**changes: object) -> dict:
    s = SCENE.model_dump(mode="json")
    s.update(changes)
    return s


GOOD = {"story": "He walks to the gate.", "scene_name": "yard"}

# name -> (request, expected status, type, field of the direct generation)
# found without planning: refused at submission
BAD = {
    "long_story": ({**GOOD, "story": "He walks. " * 100_000}, 413, "story_too_long", "story"),
    "blank_story": ({**GOOD, "story": "   \n "}, 422, "empty_story", "story"),
    "unknown_blend": ({**GOOD, "blend_method": "teleport"}, 422, None, "blend_method"),
    "unknown_scene": ({"story": GOOD["story"], "scene_name": "moon"}, 404, "not_found", "scene_name"),
    "no_rig_to_retarget_from": ({**GOOD, "rig": {"name": "nobody"}}, 422, "invalid_rig", "rig"),  # fake_db: none
}
# found when the story is planned: a failed job
WHEN_PLANNED = {
    "inverted_bounds": ({"story": GOOD["story"], "scene": scene(bounds={"min": [50, 500], "max": [-50, -50]})},
                        422, "invalid_scene", "scene.bounds"),
    "too_much_motion": ({**GOOD, "story": "He walks to the gate. He waits for 9 minutes. He waits for 9 minutes."}, 422,
                        "motion_too_long", "story"),
    "nothing_to_do": ({**GOOD, "story": "The sky is blue."}, 422, None, "story"),
}


async def test_jobs_refuse_what_generate_refuses_with_the_same_answer(gateway_env) -> None:
    async with client() as c:
        assert (await c.post("/v1/generate", json=GOOD)).status_code == 200
        for name, (req, status, etype, field) in BAD.items():
            direct = await c.post("/v1/generate", json=req)
            job = await c.post("/v1/jobs", json={"request": req})
            assert direct.status_code == status, (name, direct.text[:300])
            assert job.status_code == status, (name, job.text[:300])
            d, j = direct.json()["error"], job.json()["error"]
            assert d["field"] == field and j["field"] == f"request.{field}", (name, d, j)
            assert d["type"] == j["type"] and (etype is None or d["type"] == etype), (name, d, j)
            assert d["message"] == j["message"], name
            # the same mistake as item 3 of a batch names the item
            batch = await c.post("/v1/jobs", json={"batch": [GOOD, GOOD, GOOD, req]})
            assert batch.status_code == status and batch.json()["error"]["field"] == f"batch[3].{field}", name
        # nothing of the refused submissions was recorded or queued
        redis = await c._transport.app.state.redis.get()  # type: ignore[attr-defined]
        assert await redis.scard(keys.active_jobs("open")) == 0
        assert await redis.zcard(keys.ARQ_QUEUE) == 0


def test_an_unknown_rig_name_is_refused_without_planning(tmp_path) -> None:
    from gateway.errors import GatewayError
    from gateway.rigs import RigStore
    from gateway.validation import check_submission
    from proto.v1.gateway import GenerateRequest

    pipeline = scheduler_pipeline()
    pipeline.db.rig = object()  # a database with a rig to retarget from; the server's rigs: none
    pipeline.rigs = RigStore(tmp_path)
    request = GenerateRequest.model_validate({**GOOD, "rig": {"name": "robot"}})
    with pytest.raises(GatewayError) as err:
        check_submission(pipeline, request, prefix="batch[2].")
    assert err.value.status == 404 and err.value.field == "batch[2].rig.name", err.value
    assert "known rigs: none" in err.value.message


async def test_a_story_the_scheduler_refuses_is_a_failed_job_with_the_direct_answer(gateway_env, workers) -> None:
    """The gateway does not plan jobs (a batch's planning is the workers' CPU, not the
    gateway's): the job is accepted, and its worker fails it with the error POST /v1/generate gives."""
    workers.start(1, **SCHEDULER_WORKER)
    async with client() as c:
        for name, (req, status, etype, field) in WHEN_PLANNED.items():
            direct = await c.post("/v1/generate", json=req)
            assert direct.status_code == status, (name, direct.text[:300])
            d = direct.json()["error"]
            assert d["field"] == field and (etype is None or d["type"] == etype), (name, d)
            r = await c.post("/v1/jobs", json={"batch": [GOOD, req]})
            assert r.status_code == 202, (name, r.text[:300])
            good, bad = (j["id"] for j in r.json()["jobs"])
            failed = await wait_for(c, bad, {"failed", "complete", "cancelled"}, timeout=60)
            assert failed["status"] == "failed" and failed["error"] == d, (name, failed)
            assert (await wait_for(c, good, {"failed", "complete"}, timeout=60))["status"] == "complete", name
            result = await c.get(f"/v1/jobs/{bad}/result")
            assert result.status_code == 409 and d["message"] in result.json()["error"]["message"], name
        redis = await c._transport.app.state.redis.get()  # type: ignore[attr-defined]
        assert await redis.scard(keys.active_jobs("open")) == 0  # failed jobs free their slots


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
async def test_non_finite_numbers_in_a_scene_are_refused(gateway_env, bad: float) -> None:
    body = {"story": GOOD["story"], "scene": scene(bounds={"min": [bad, -50], "max": [50, 500]})}
    raw = json.dumps(body)  # NaN / Infinity / -Infinity, as Python's json writes them
    assert "NaN" in raw or "Infinity" in raw
    async with client() as c:
        for path, sent, prefix in (("/v1/generate", body, ""), ("/v1/jobs", {"request": body}, "request.")):
            r = await c.post(path, content=json.dumps(sent), headers={"Content-Type": "application/json"})
            assert r.status_code == 422, (path, r.text)
            assert r.json()["error"]["field"] == f"{prefix}scene.bounds.min[0]", r.json()
            assert "finite" in r.json()["error"]["message"]


async def test_a_batch_error_names_the_item_and_the_field(gateway_env) -> None:
    async with client() as c:
        r = await c.post("/v1/jobs", json={"batch": [GOOD, GOOD, {"scene_name": "yard"}]})
        assert r.status_code == 422
        err = r.json()["error"]
        assert err["field"] == "batch[2].story" and err["message"].startswith("batch[2].story:"), err
        assert "JobCreateOne" not in err["message"]
        r = await c.post("/v1/jobs", json={"batch": [GOOD, {**GOOD, "seed": -1}]})
        assert r.status_code == 422 and r.json()["error"]["field"] == "batch[1].seed", r.json()
        r = await c.post("/v1/jobs", json={"request": {"scene_name": "yard"}})
        assert r.status_code == 422 and r.json()["error"]["field"] == "request.story", r.json()
        r = await c.post("/v1/jobs", json={"requests": [GOOD]})
        assert r.status_code == 422 and r.json()["error"]["field"] in ("request", "batch"), r.json()
        assert (await c.post("/v1/jobs", json={"batch": [GOOD]})).status_code == 202


async def test_a_job_whose_stored_request_cannot_be_read_fails_instead_of_running_forever(
        gateway_env, workers) -> None:
    """A record written before this fix (NaN stored as null) must not stay 'running' forever."""
    workers.start(1)
    async with client() as c:
        r = await c.post("/v1/jobs", json={"request": GOOD})
        assert r.status_code == 202
        [ok] = r.json()["jobs"]
        # a second job, recorded and queued as a gateway without the check did: NaN became null
        svc = await c._transport.app.state.jobs.service()  # type: ignore[attr-defined]
        from proto.v1.jobs import JobSpec

        spec = JobSpec.model_validate(GOOD)
        code, rec = await svc.store.create("open", spec, "jbrokenrequest0001", active_limit=-1)
        assert code == 1
        broken = json.loads(rec["request"])
        broken.pop("scene_name")
        broken["scene"] = scene(bounds={"min": [None, -50], "max": [50, 500]})
        await svc.redis.hset(keys.job("jbrokenrequest0001"), "request", json.dumps(broken))
        await svc.enqueue("jbrokenrequest0001")
        job = await wait_for(c, "jbrokenrequest0001", {"failed", "complete", "cancelled"}, timeout=20)
        assert job["status"] == "failed" and job["error"]["type"] == "invalid_job_request", job
        assert job["expires_at"] is not None
        assert not await svc.redis.sismember(keys.active_jobs("open"), "jbrokenrequest0001")
        assert (await wait_for(c, ok["id"], {"complete", "failed"}))["status"] == "complete"
        await asyncio.sleep(0)
