"""The gateway's deadline reaches a stage run as its own service (proto.v1.deadline): the stage
runs its CPU-bound work under motioncore.budget from the header and answers the embedded shape's
503 deadline_exceeded, and the work stops with it. Here the stage is a real HTTP server (the
scheduler's app on uvicorn in a thread) around a planner that spins until its budget runs out;
tests/gateway/test_stage_budget_processes.py does it with the three real stage processes."""

from __future__ import annotations

import threading
import time

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.pipeline.deadline import stage_deadline, stage_headers
from gateway.pipeline.http import HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from motioncore import budget
from proto.v1.deadline import DEADLINE_HEADER, MAX_DEADLINE_MS, deadline_header, parse_deadline_ms
from services.scheduler.app import create_app as scheduler_app
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db
from tests.gateway.servers import serve


class SpinningScheduler(FakeScheduler):
    """Plans for ever, looking at the time budget as the real planner's loops do; without a
    budget it gives up by itself after `give_up_s` (so a failing test cannot hang)."""

    settings = None

    def __init__(self, give_up_s: float = 10.0) -> None:
        self.stopped = threading.Event()
        self.spun_s = 0.0
        self.give_up_s = give_up_s

    def plan(self, story, scene, backend="rules", vocabulary=None, gait_speeds=None):  # type: ignore[no-untyped-def]
        started = time.monotonic()
        try:
            while time.monotonic() - started < self.give_up_s:
                budget.check("planning paths through the scene")
                sum(range(1000))
            return super().plan(story, scene, backend, vocabulary)
        finally:
            self.spun_s = time.monotonic() - started
            self.stopped.set()


def test_the_header_is_a_whole_number_of_milliseconds() -> None:
    assert deadline_header(1.2345) == {DEADLINE_HEADER: "1234"}
    assert deadline_header(-3.0) == deadline_header(float("nan")) == {DEADLINE_HEADER: "0"}
    assert deadline_header(1e12) == {DEADLINE_HEADER: str(MAX_DEADLINE_MS)}
    assert parse_deadline_ms(None) is None and parse_deadline_ms(" 250 ") == 0.25
    for bad in ("-1", "1.5", "1e3", "", "abc", "٣", str(MAX_DEADLINE_MS + 1), "9" * 40):
        with pytest.raises(ValueError, match=DEADLINE_HEADER):
            parse_deadline_ms(bad)


def test_a_stage_is_given_less_than_what_is_left() -> None:
    """So that its own answer comes back before the gateway stops waiting."""
    assert stage_headers() == {}
    with stage_deadline(20.0):
        assert 18_900 <= int(stage_headers()[DEADLINE_HEADER]) <= 19_000  # 1 s kept back
    with stage_deadline(0.4):
        assert 280 <= int(stage_headers()[DEADLINE_HEADER]) <= 300  # a quarter kept back


def test_a_malformed_deadline_header_is_a_400_naming_it() -> None:
    with TestClient(scheduler_app(SpinningScheduler(give_up_s=0.0))) as c:
        r = c.post("/v1/plan", json={"story": "Walk.", "scene": SCENE.model_dump()}, headers={DEADLINE_HEADER: "soon"})
        assert r.status_code == 400, r.text
        assert r.json()["error"]["field"] == DEADLINE_HEADER
        # without the header: no deadline (the spinning planner gives up by itself at once here)
        assert c.post("/v1/plan", json={"story": "Walk.", "scene": SCENE.model_dump()}).status_code == 200


def test_the_stage_service_stops_at_the_header_deadline() -> None:
    scheduler = SpinningScheduler()
    with TestClient(scheduler_app(scheduler)) as c:
        started = time.monotonic()
        r = c.post("/v1/plan", json={"story": "Walk.", "scene": SCENE.model_dump()}, headers={DEADLINE_HEADER: "300"})
        took = time.monotonic() - started
    assert r.status_code == 503 and int(r.headers["Retry-After"]) >= 1, r.text
    error = r.json()["error"]
    assert error["type"] == "deadline_exceeded" and error["message"].startswith(
        "the scheduler stage's work (planning paths through the scene) took longer than this request's deadline")
    assert scheduler.stopped.is_set() and scheduler.spun_s < 1.0 and took < 3.0, (scheduler.spun_s, took)


def _embedded_answer(scheduler: SpinningScheduler, deadline_s: float) -> dict:
    stages = Stages(InProcessScheduler(scheduler), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    settings = GatewaySettings(stage_deadline_s=deadline_s)
    with TestClient(create_app(settings, pipeline=Pipeline(stages, fake_db(), settings,
                                                           SceneStore({"yard": SCENE})))) as c:
        r = c.post("/v1/generate", json={"story": "Walk to the gate.", "scene_name": "yard"})
    assert r.status_code == 503, r.text
    return r.json()["error"]


def test_the_distributed_gateway_answers_what_the_embedded_one_does_and_the_stage_stops() -> None:
    deadline_s = 1.0
    embedded = _embedded_answer(SpinningScheduler(), deadline_s)
    remote = SpinningScheduler()
    with serve(scheduler_app(remote)) as url:
        settings = GatewaySettings(stage_deadline_s=deadline_s, read_timeout_s=30.0, retries=0)
        stages = Stages(HttpScheduler(url, settings), InProcessRetrieval(FakeMatcher()),
                        InProcessBlender(FakeBlender()))
        pipeline = Pipeline(stages, fake_db(), settings, SceneStore({"yard": SCENE}))
        with TestClient(create_app(settings, pipeline=pipeline)) as c:
            for _ in range(2):  # the first request of an app imports the routes' encoders (~1.5 s)
                remote.stopped.clear()
                started = time.monotonic()
                r = c.post("/v1/generate", json={"story": "Walk to the gate.", "scene_name": "yard"})
                took = time.monotonic() - started
                assert remote.stopped.wait(2.0)
        pipeline.stages.close()
    assert r.status_code == 503 and int(r.headers["Retry-After"]) >= 1, r.text
    assert r.json()["error"] == embedded  # type, message and field: the same answer in both shapes
    # the stage stopped inside the deadline (with what the gateway keeps back for its answer),
    # and the client had its answer within it: before, the stage spun its full 10 s after the
    # gateway's 503 "no answer within the request's deadline"
    assert remote.spun_s < deadline_s and took < deadline_s + 1.0, (remote.spun_s, took)
