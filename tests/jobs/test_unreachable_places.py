"""POST /v1/jobs refuses a story that sends the character where nobody can reach, naming the place."""

from __future__ import annotations

import httpx

from gateway.jobs import keys
from tests.gateway.test_gait_speeds import WALLED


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


async def test_jobs_name_the_unreachable_place(gateway_env) -> None:
    bad = {"story": "He walks to the yard. He waves at the well.", "scene": WALLED}
    good = {"story": "He walks to the yard.", "scene": WALLED}
    message = "Location 'well' at [5.0, 5.0] is inside an obstacle; nobody can reach it."
    async with _client() as c:
        r = await c.post("/v1/jobs", json={"request": bad})
        assert r.status_code == 422, r.text
        assert r.json()["error"] == {"type": "unreachable_location", "message": message,
                                     "field": "request.scene.locations[1].position"}
        r = await c.post("/v1/jobs", json={"batch": [good, bad]})
        assert r.status_code == 422 and r.json()["error"]["field"] == "batch[1].scene.locations[1].position"
        redis = await c._transport.app.state.redis.get()  # type: ignore[attr-defined]
        assert await redis.zcard(keys.ARQ_QUEUE) == 0  # nothing was queued
        assert (await c.post("/v1/jobs", json={"request": good})).status_code == 202  # unused: fine
