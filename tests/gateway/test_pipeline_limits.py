"""The gateway app builds its pipeline with the request limits: the pipeline it serves is the
one it built (no wrapper around it), holds the app's limits, and plans a request once."""

from __future__ import annotations

from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import DatabaseView, Pipeline
from gateway.pipeline.stages import Stages
from gateway.settings import GatewaySettings
from proto.v1.plan import Plan, Scene
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db


class CountingScheduler(FakeScheduler):
    def __init__(self) -> None:
        self.plans = 0

    def plan(self, story: str, scene: Scene, backend: str = "rules", vocabulary=None) -> Plan:
        self.plans += 1
        return super().plan(story, scene, backend, vocabulary)


def test_the_app_serves_the_pipeline_it_built_with_its_limits(tmp_path, monkeypatch) -> None:
    (tmp_path / "yard.json").write_text(SCENE.model_dump_json())
    monkeypatch.setenv("STORYMOTION_MAX_SCENE_LOCATIONS", "1")
    # the fake database is a DatabaseView already: build_pipeline takes it as it is
    monkeypatch.setattr(DatabaseView, "from_database", classmethod(lambda cls, db: db))
    scheduler = CountingScheduler()
    stages = Stages(InProcessScheduler(scheduler), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    settings = GatewaySettings(scenes_dir=tmp_path)
    with TestClient(create_app(settings, stages, db=fake_db())) as client:
        pipeline = client.app.state.pipeline
        assert type(pipeline) is Pipeline and pipeline.limits is client.app.state.limits
        assert pipeline.limits.max_scene_locations == 1

        r = client.post("/v1/generate", json={"story": "Walk to the gate.", "scene_name": "yard", "format": "json"})
        assert r.status_code == 200, r.text
        assert scheduler.plans == 1  # checked once: the plan the check made is the one generated

        inline = SCENE.model_dump(mode="json")
        inline["locations"] = [*inline["locations"], {**inline["locations"][0], "name": "second"}]
        r = client.post("/v1/generate", json={"story": "Walk to the gate.", "scene": inline, "format": "json"})
        assert r.status_code == 413 and r.json()["error"]["type"] == "scene_too_large", r.text
        assert r.json()["error"]["field"] == "scene.locations"
        assert scheduler.plans == 1  # refused before planning
