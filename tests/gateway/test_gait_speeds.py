"""The gateway sends its database's gait speeds with every plan, and a place nobody can reach is
a 422 naming it before any frame."""

from __future__ import annotations

import json

import httpx
import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.pipeline.factory import gait_speeds_of
from gateway.pipeline.http import HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from proto.v1.plan import GaitSpeed
from services.scheduler.domain import Scheduler
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db

ROWS = [GaitSpeed(content="run", steady_mps=2.0, min_mps=1.5, max_mps=2.5, clips=4)]
WALLED = {
    "name": "walled", "bounds": {"min": [-10, -10], "max": [10, 10]},
    "start": {"position": [-8, -8], "facing": 0},
    "locations": [{"name": "yard", "position": [-5, 5]}, {"name": "well", "position": [5, 5]}],
    "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1.5}],
}


def test_the_database_table_becomes_wire_rows(motion_db) -> None:
    rows = gait_speeds_of(motion_db)
    assert rows and all(isinstance(r, GaitSpeed) for r in rows)
    assert {r.content for r in rows if r.style is None} >= {"walk", "run", "dash"}
    assert gait_speeds_of(fake_db()) is None  # a stand-in without a table


def test_in_process_scheduler_plans_with_the_table_it_was_given() -> None:
    client = InProcessScheduler(Scheduler(), ROWS)
    plan = client.plan("He runs to the gate.", SCENE, "rules", None)
    assert plan.segments[0].end_s == pytest.approx(10.0 / 2.0)
    # without one: the constants (3 m/s); a fake scheduler is called as before
    assert InProcessScheduler(Scheduler()).plan("He runs to the gate.", SCENE, "rules", None).duration_s == \
        pytest.approx(10.0 / 3.0, abs=1 / 30)
    assert InProcessScheduler(FakeScheduler()).plan("Walk.", SCENE, "rules", None).segments


def test_http_scheduler_sends_the_table_in_the_plan_request() -> None:
    bodies = []

    def handler(request: httpx.Request) -> httpx.Response:
        bodies.append(json.loads(request.content))
        return httpx.Response(200, json=FakeScheduler().plan("Walk.", SCENE).model_dump(mode="json"))

    client = HttpScheduler("http://scheduler", GatewaySettings(), transport=httpx.MockTransport(handler),
                           gait_speeds=ROWS)
    client.plan("Walk.", SCENE, "rules", None)
    assert bodies[0]["gait_speeds"] == [ROWS[0].model_dump(mode="json")]
    HttpScheduler("http://scheduler", GatewaySettings(), transport=httpx.MockTransport(handler)).plan(
        "Walk.", SCENE, "rules", None)
    assert bodies[1]["gait_speeds"] is None


def _client() -> TestClient:
    stages = Stages(InProcessScheduler(Scheduler(), ROWS), InProcessRetrieval(FakeMatcher()),
                    InProcessBlender(FakeBlender()))
    pipeline = Pipeline(stages, fake_db(), GatewaySettings(), SceneStore({"yard": SCENE}))
    return TestClient(create_app(GatewaySettings(), pipeline=pipeline))


def test_generate_refuses_a_story_that_goes_where_nobody_can_reach() -> None:
    with _client() as client:
        resp = client.post("/v1/generate", json={"story": "He walks to the well.", "scene": WALLED})
        assert resp.status_code == 422, resp.text
        assert resp.json()["error"] == {
            "type": "unreachable_location", "field": "scene.locations[1].position",
            "message": "Location 'well' at [5.0, 5.0] is inside an obstacle; nobody can reach it."}
        ok = client.post("/v1/generate", json={"story": "He walks to the yard.", "scene": WALLED, "format": "json"})
        assert ok.status_code == 200, ok.text
        assert any("'well'" in w for w in ok.json()["plan"]["warnings"])
