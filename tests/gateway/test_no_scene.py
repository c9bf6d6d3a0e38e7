"""A story without a scene happens on the open floor: the CLI (`plan`,
`generate`, with `--text` and `--scene-name`), POST /v1/generate, the WebSocket and the
scheduler's POST /v1/plan; the named scene 'open-floor' is listed with the others."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from gateway.scenes import SceneStore
from proto.v1.open_floor import OPEN_FLOOR_HALF_SIZE_M, OPEN_FLOOR_NAME, open_floor_scene
from proto.v1.plan import Plan
from storymotion.cli import build_cli
from tests.gateway.fakes import SCENE, fake_pipeline

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "examples" / "scenes"
STORY = "A person walks forward. A person walks on."  # plans in the open floor (real parser) and the fakes


def test_the_open_floor_is_as_documented():
    scene = open_floor_scene()
    assert scene.name == OPEN_FLOOR_NAME == "open-floor" and scene.obstacles == [] and scene.locations == []
    h = OPEN_FLOOR_HALF_SIZE_M
    assert scene.bounds.min == [-h, -h] and scene.bounds.max == [h, h] and h == 50.0
    assert scene.start.position == [0.0, 0.0] and scene.start.facing == 0.0
    assert open_floor_scene() is not open_floor_scene()  # each caller its own copy


def test_the_server_lists_the_open_floor_beside_its_scenes(tmp_path: Path):
    store = SceneStore.from_dir(SCENES)
    assert set(store.names()) == {"apartment", "dojo", "park", "plaza", "open-floor"}
    assert store.get("open-floor") == open_floor_scene()
    # a folder's own open-floor.json wins over the built-in one
    own = open_floor_scene().model_copy(update={"description": "ours"})
    (tmp_path / "open-floor.json").write_text(own.model_dump_json())
    assert SceneStore.from_dir(tmp_path).get("open-floor").description == "ours"


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------


@pytest.fixture
def cli(monkeypatch: pytest.MonkeyPatch):
    import gateway.pipeline.factory as factory

    monkeypatch.setattr(factory, "build_pipeline", lambda settings, stages=None, db=None: fake_pipeline())
    return build_cli()


def test_generate_takes_text_inline_and_needs_no_scene(cli, tmp_path: Path):
    runner = CliRunner()
    out = tmp_path / "a.json"
    r = runner.invoke(cli, ["generate", "--text", STORY, "-o", str(out), "--blend-method", "pmt", "--json"])
    assert r.exit_code == 0, r.output
    result = json.loads(out.read_text())
    assert result["plan"]["scene"] == "open-floor"  # the fake scheduler names the scene it was given
    r = runner.invoke(cli, ["generate", "--text", STORY, "--scene-name", "open-floor", "-o", str(out)])
    assert r.exit_code == 0, r.output
    story = tmp_path / "story.txt"
    story.write_text(STORY)
    (tmp_path / "scene.json").write_text(SCENE.model_dump_json())
    for args, field in (
        ([str(story), "--text", STORY], "story"),  # a file and --text
        ([], "story"),  # neither
        (["--text", STORY, "--scene", str(tmp_path / "scene.json"), "--scene-name", "park"], "scene"),
        (["--text", STORY, "--scene-name", "moon"], "scene_name"),
        (["--text", "We walk to the bench."], "story"),  # the open floor names no places
    ):
        r = runner.invoke(cli, ["generate", *args, "-o", str(out), "--json"])
        assert r.exit_code == 2, (args, r.output)
        assert json.loads(r.stdout.strip().splitlines()[0])["error"]["field"] == field, (args, r.output)


def test_plan_takes_text_a_scene_name_or_no_scene():
    runner = CliRunner()
    cli = build_cli()
    r = runner.invoke(cli, ["plan", "--text", "A person bows.", "--json"])
    assert r.exit_code == 0, r.output
    plan = Plan.model_validate_json(r.stdout.strip().splitlines()[-1])
    assert plan.scene == "open-floor" and plan.start_position == [0.0, 0.0] and plan.start_facing == 0.0
    assert [s.action for s in plan.segments] == ["bow"]
    r = runner.invoke(cli, ["plan", "--text", "He walks to the fountain.", "--scene-name", "park", "--json"])
    assert r.exit_code == 0, r.output
    plan = Plan.model_validate_json(r.stdout.strip().splitlines()[-1])
    assert plan.scene == "park" and plan.segments[0].location == "fountain"
    r = runner.invoke(cli, ["plan", "--text", "He bows.", "--scene-name", "moon", "--json"])
    assert r.exit_code == 2
    err = json.loads(r.stdout.strip().splitlines()[0])["error"]
    assert err["field"] == "scene_name" and "open-floor" in err["message"] and "park" in err["message"]
    r = runner.invoke(cli, ["plan", "--text", "He bows.", "--scene", str(SCENES / "park.json"),
                            "--scene-name", "park", "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout.strip().splitlines()[0])["error"]["field"] == "scene"
    r = runner.invoke(cli, ["plan", "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout.strip().splitlines()[0])["error"]["field"] == "story"


def test_plan_of_one_inline_sentence_in_a_fresh_process():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    exe = Path(sys.executable).with_name("storymotion")
    done = subprocess.run([str(exe), "plan", "--text", "A person waves.", "--json"], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    plan = Plan.model_validate_json(done.stdout)
    assert plan.scene == "open-floor" and plan.segments[0].kind == "action"


# --------------------------------------------------------------------------------------------
# API: the gateway (in process, fake motion stages) and the scheduler service
# --------------------------------------------------------------------------------------------


def _real_scheduler_pipeline():
    """The gateway's pipeline with the real scheduler and the fake matcher and blender."""
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.settings import GatewaySettings
    from services.scheduler.domain import Scheduler
    from tests.gateway.fakes import FakeBlender, FakeMatcher, fake_db

    stages = Stages(InProcessScheduler(Scheduler()), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    return Pipeline(stages, fake_db(), GatewaySettings(), SceneStore.from_dir(SCENES))


def test_generate_and_the_websocket_without_a_scene_use_the_open_floor():
    from gateway.app import create_app
    from gateway.settings import GatewaySettings

    with TestClient(create_app(GatewaySettings(), pipeline=_real_scheduler_pipeline())) as client:
        r = client.post("/v1/generate", json={"story": STORY, "format": "json"})
        assert r.status_code == 200, r.text
        plan = Plan.model_validate(r.json()["plan"])
        assert plan.scene == "open-floor" and plan.start_position == [0.0, 0.0]
        assert all(abs(c) <= OPEN_FLOOR_HALF_SIZE_M for s in plan.segments for p in s.path for c in p)
        r = client.post("/v1/generate", json={"story": STORY, "scene_name": "open-floor", "format": "json"})
        assert r.status_code == 200 and r.json()["plan"]["scene"] == "open-floor"
        r = client.post("/v1/generate", json={"story": STORY, "scene": SCENE.model_dump(), "scene_name": "park"})
        assert r.status_code == 422, r.text
        r = client.post("/v1/generate", json={"story": "He walks to the bench."})
        assert r.status_code == 422 and r.json()["error"]["field"] == "story"
        assert "no named places" in r.json()["error"]["message"]
        assert "open-floor" in client.get("/v1/scenes").json()
        with client.websocket_connect("/v1/stream") as ws:
            ws.send_text(json.dumps({"story": STORY}))
            first = json.loads(ws.receive_text())
            while True:
                m = json.loads(ws.receive_text())
                if m["type"] in ("done", "error"):
                    break
        assert first["type"] == "plan" and first["plan"]["scene"] == "open-floor" and m["type"] == "done"


def test_the_scheduler_service_plans_without_a_scene():
    from services.scheduler.app import create_app

    with TestClient(create_app()) as client:
        r = client.post("/v1/plan", json={"story": "A person walks forward and bows."})
        assert r.status_code == 200, r.text
        plan = Plan.model_validate(r.json())
        assert plan.scene == "open-floor" and plan.start_position == [0.0, 0.0] and plan.start_facing == 0.0
        park = json.loads((SCENES / "park.json").read_text())
        r = client.post("/v1/plan", json={"story": "He walks to the bench.", "scene": park})
        assert r.status_code == 200 and r.json()["scene"] == "park"
        r = client.post("/v1/plan", json={"story": "He walks to the bench.", "scene": None})
        assert r.status_code == 422 and r.json()["error"]["field"] == "story"
