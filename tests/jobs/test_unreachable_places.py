"""A job whose story sends the character where nobody can reach fails, naming the place, with
the answer POST /v1/generate gives (the worker plans it)."""

from __future__ import annotations

import httpx

from gateway.jobs import keys
from tests.gateway.test_gait_speeds import WALLED
from tests.jobs.conftest import wait_for
from tests.jobs.test_validation import SCHEDULER_WORKER


def _client() -> httpx.AsyncClient:
    from gateway.app import create_app
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.scenes import SceneStore
    from gateway.settings import GatewaySettings
    from services.scheduler.domain import Scheduler
    from tests.gateway.fakes import FakeBlender, FakeMatcher, fake_db

    stages = Stages(InProcessScheduler(Scheduler()), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    app = create_app(pipeline=Pipeline(stages, fake_db(), GatewaySettings(), SceneStore({})))
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1", timeout=30)


async def test_jobs_name_the_unreachable_place(gateway_env, workers) -> None:
    bad = {"story": "He walks to the yard. He waves at the well.", "scene": WALLED}
    good = {"story": "He walks to the yard.", "scene": WALLED}
    error = {"type": "unreachable_location", "field": "scene.locations[1].position",
             "message": "Location 'well' at [5.0, 5.0] is inside an obstacle; nobody can reach it."}
    workers.start(1, **SCHEDULER_WORKER)
    async with _client() as c:
        direct = await c.post("/v1/generate", json=bad)
        assert direct.status_code == 422 and direct.json()["error"] == error, direct.text
        r = await c.post("/v1/jobs", json={"batch": [good, bad]})
        assert r.status_code == 202, r.text
        ok, refused = (j["id"] for j in r.json()["jobs"])
        job = await wait_for(c, refused, {"failed", "complete", "cancelled"}, timeout=60)
        assert job["status"] == "failed" and job["error"] == error, job
        # the unused place is fine
        assert (await wait_for(c, ok, {"failed", "complete"}, timeout=60))["status"] == "complete"
        redis = await c._transport.app.state.redis.get()  # type: ignore[attr-defined]
        assert await redis.scard(keys.active_jobs("open")) == 0
