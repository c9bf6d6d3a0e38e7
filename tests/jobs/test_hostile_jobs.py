"""The jobs' limits against hostile use, on a real Redis: quotas and the rate limit
are settled at submission (a batch is charged per story) and the gateway plans no story (its
workers do), job event streams
take the key's stream slots, listings are paged in Redis, queued records have a TTL, stored
results have a per-key total, and free text is bounded."""

from __future__ import annotations

import asyncio
import os

import httpx
import pytest

from gateway.jobs import keys
from gateway.jobs.store import JobStore, ResultQuotaExceeded
from proto.v1.jobs import JobSpec, JobStatus
from tests.gateway.fakes import SCENE, FakeScheduler
from tests.jobs.conftest import spec_body


class CountingScheduler(FakeScheduler):
    def __init__(self) -> None:
        self.plans = 0

    def plan(self, story, scene, backend="rules", vocabulary=None):
        self.plans += 1
        return super().plan(story, scene, backend, vocabulary)


def _client(scheduler: FakeScheduler | None = None) -> httpx.AsyncClient:
    from gateway.app import create_app
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.scenes import SceneStore
    from gateway.settings import GatewaySettings
    from tests.gateway.fakes import FakeBlender, FakeMatcher, fake_db

    stages = Stages(InProcessScheduler(scheduler or FakeScheduler()), InProcessRetrieval(FakeMatcher()),
                    InProcessBlender(FakeBlender()))
    pipeline = Pipeline(stages, fake_db(), GatewaySettings(), SceneStore({"yard": SCENE}))
    app = create_app(pipeline=pipeline)
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1", timeout=30)


async def test_the_job_quota_is_checked_and_the_gateway_plans_no_story(gateway_env) -> None:
    gateway_env(max_active_jobs_per_key="3")
    scheduler = CountingScheduler()
    async with _client(scheduler) as c:
        r = await c.post("/v1/jobs", json={"batch": [spec_body()] * 4})
        assert r.status_code == 429 and r.json()["error"]["type"] == "too_many_jobs", r.text
        assert int(r.headers["Retry-After"]) >= 1
        assert scheduler.plans == 0
        assert (await c.post("/v1/jobs", json={"batch": [spec_body()] * 3})).status_code == 202
        assert scheduler.plans == 0  # accepted: its worker plans each story


async def test_a_batch_is_charged_one_request_per_story(gateway_env) -> None:
    gateway_env(rate_per_s="0.5", rate_burst="6")
    scheduler = CountingScheduler()
    async with _client(scheduler) as c:
        assert (await c.post("/v1/jobs", json={"batch": [spec_body()] * 5})).status_code == 202  # 5 of 6
        r = await c.post("/v1/jobs", json={"batch": [spec_body()] * 2})  # 1 token left: the request passes,
        assert r.status_code == 429 and r.json()["error"]["type"] == "rate_limited", r.text  # its 2nd story not
        assert "2 stories" in r.json()["error"]["message"] and int(r.headers["Retry-After"]) >= 1
        assert scheduler.plans == 0


async def test_a_batch_larger_than_the_burst_goes_once_then_the_key_waits(gateway_env) -> None:
    gateway_env(rate_per_s="0.5", rate_burst="4")
    async with _client() as c:
        assert (await c.post("/v1/jobs", json={"batch": [spec_body()] * 10})).status_code == 202
        r = await c.get("/v1/jobs")
        assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 10  # 6 tokens of debt at 0.5/s


async def test_job_event_streams_take_the_keys_stream_slots(gateway_env) -> None:
    gateway_env(max_streams_per_key="1")
    async with _client() as c:
        job = (await c.post("/v1/jobs", json={"request": spec_body()})).json()["jobs"][0]["id"]
        first = asyncio.create_task(c.get(f"/v1/jobs/{job}/events"))  # open until the job ends
        await asyncio.sleep(0.5)
        r = await c.get(f"/v1/jobs/{job}/events")
        assert r.status_code == 429 and r.json()["error"]["type"] == "too_many_streams", r.text
        r = await c.post("/v1/generate", json=spec_body())
        assert r.status_code == 429  # one budget for every kind of stream
        assert (await c.delete(f"/v1/jobs/{job}")).status_code == 200
        done = await asyncio.wait_for(first, 10)
        assert "event: deleted" in done.text
        assert (await c.post("/v1/generate", json=spec_body())).status_code == 200  # the slot is free again


async def test_listing_one_job_reads_one_record(gateway_env, redis_server) -> None:
    async with _client() as c:
        r = await c.post("/v1/jobs", json={"batch": [spec_body()] * 40})
        assert r.status_code == 202
        newest = r.json()["jobs"][-1]["id"]
        redis = redis_server.client()

        def hgetalls() -> int:
            return int(redis.info("commandstats").get("cmdstat_hgetall", {}).get("calls", 0))

        before = hgetalls()
        page = (await c.get("/v1/jobs", params={"limit": 1})).json()
        assert hgetalls() - before == 1
        assert page["total"] == 40 and [j["id"] for j in page["jobs"]] == [newest]
        # an expired record is skipped and the page still fills
        redis.delete(keys.job(newest))
        page = (await c.get("/v1/jobs", params={"limit": 2})).json()
        assert page["total"] == 39 and len(page["jobs"]) == 2 and newest not in [j["id"] for j in page["jobs"]]
        page = (await c.get("/v1/jobs", params={"limit": 5, "offset": 36})).json()
        assert len(page["jobs"]) == 3
        queued = (await c.get("/v1/jobs", params={"limit": 3, "status": "queued"})).json()
        assert len(queued["jobs"]) == 3


async def test_queued_records_have_a_ttl(gateway_env, redis_server) -> None:
    from gateway.jobs.settings import JobsSettings

    async with _client() as c:
        job = (await c.post("/v1/jobs", json={"request": spec_body()})).json()["jobs"][0]["id"]
    ttl = redis_server.client().ttl(keys.job(job))
    assert 0 < ttl <= JobsSettings().active_ttl_s()


async def test_free_text_is_bounded(gateway_env) -> None:
    scene = SCENE.model_dump(mode="json")
    async with _client() as c:
        for bad, field in (({"description": "x" * 100_000}, "request.scene.description"),
                           ({"locations": [{"name": "gate", "position": [0, 10], "aliases": ["a" * 65]}]},
                            "request.scene.locations[0].aliases[0]"),
                           ({"locations": [{"name": "gate", "position": [0, 10],
                                            "aliases": [f"gate {i}" for i in range(33)]}]},
                            "request.scene.locations[0].aliases")):
            r = await c.post("/v1/jobs", json={"request": {"story": "He walks.", "scene": {**scene, **bad}}})
            assert r.status_code == 422 and r.json()["error"]["field"] == field, r.text


async def test_stored_results_have_a_per_key_total(redis_server) -> None:
    from redis.asyncio import Redis

    redis = Redis.from_url(redis_server.url)
    store = JobStore(redis, result_ttl_s=600, active_ttl_s=600, max_stored_bytes_per_key=3000)
    spec = JobSpec.model_validate(spec_body())
    try:
        ids = []
        for n in range(3):
            code, record = await store.create("alice", spec, f"j{n}")
            assert code == 1
            ids.append(record["id"])
        blob = os.urandom(1400)  # stored as given (compressed=True): 1,400 bytes each
        assert await store.finish(ids[0], JobStatus.complete, owner="alice", results={"json": blob},
                                  compressed=True) is JobStatus.complete
        assert await store.finish(ids[1], JobStatus.complete, owner="alice", results={"json": blob},
                                  compressed=True) is JobStatus.complete
        with pytest.raises(ResultQuotaExceeded):
            await store.finish(ids[2], JobStatus.complete, owner="alice", results={"json": blob}, compressed=True)
        assert (await store.get(ids[2]))["status"] == "queued"  # nothing changed
        assert await store.stored_bytes("alice") == 2800
        await store.delete(ids[0], "alice")  # deleting a job frees its bytes
        assert await store.stored_bytes("alice") == 1400
        assert await store.finish(ids[2], JobStatus.complete, owner="alice", results={"json": blob},
                                  compressed=True) is JobStatus.complete
        assert await store.stored_bytes("bob") == 0  # per key
    finally:
        await redis.aclose()
