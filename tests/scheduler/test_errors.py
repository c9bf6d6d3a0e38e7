"""Bad input gives a clear error naming the field, through the domain API, HTTP and the CLI."""

from __future__ import annotations

import copy
import json

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from services.scheduler.app import create_app
from services.scheduler.domain import Scheduler, SchedulerError
from services.scheduler.settings import SchedulerSettings
from storymotion.cli import build_cli
from tests.scheduler.conftest import load_scene_dict

LIMIT = 2000  # characters, a small limit so the over-limit story stays small


def _scene(edit=None) -> dict:
    scene = load_scene_dict("park")
    if edit:
        edit(scene)
    return scene


def _set(path, value):
    def edit(scene):
        obj = scene
        for key in path[:-1]:
            obj = obj[key]
        obj[path[-1]] = value
    return edit


def _del(key):
    return lambda scene: scene.pop(key)


def _dup_alias(scene):
    scene["locations"][1]["aliases"].append("Fountain")


WALLED = {
    "name": "walled", "bounds": {"min": [-10, -10], "max": [10, 10]},
    "start": {"position": [-8, -8], "facing": 0},
    "locations": [{"name": "vault", "position": [5, 5]}],
    "obstacles": [{"kind": "polygon", "points": [[2, 2], [8, 2], [8, 8], [2, 8]]},
                  ],
}
WALLED_RING = copy.deepcopy(WALLED)
WALLED_RING["obstacles"] = [
    {"kind": "polygon", "points": [[2, 2], [8, 2], [8, 2.5], [2, 2.5]]},
    {"kind": "polygon", "points": [[2, 7.5], [8, 7.5], [8, 8], [2, 8]]},
    {"kind": "polygon", "points": [[2, 2], [2.5, 2], [2.5, 8], [2, 8]]},
    {"kind": "polygon", "points": [[7.5, 2], [8, 2], [8, 8], [7.5, 8]]},
]

# (id, story, scene, expected type, expected field, text the message must contain, status)
CASES = [
    ("empty", "", _scene(), "empty_story", "story", "empty", 422),
    ("blank", "   \n\t ", _scene(), "empty_story", "story", "empty", 422),
    ("too-long", "He walks to the bench. " * 100, _scene(), "story_too_long", "story", "limit", 413),
    ("unknown-location", "He walks to the castle.", _scene(), "unknown_location", "story",
     "Known locations: fountain, bench, oak tree, gate, pond, kiosk, statue, playground, flower bed", 422),
    ("unknown-nearest", "He walks to the fnt.", _scene(), "unknown_location", "story",
     "Did you mean 'fountain'", 422),
    ("unreachable", "She walks to the vault.", WALLED_RING, "unreachable_location",
     "scene.locations[0].position", "Location 'vault' at [5.0, 5.0] is enclosed by obstacles", 422),
    ("location-in-obstacle", "He walks to the vault.", WALLED, "unreachable_location",
     "scene.locations[0].position", "Location 'vault' at [5.0, 5.0] is inside an obstacle", 422),
    ("location-outside", "He waves at the kiosk.", _scene(_set(["locations", 5, "position"], [40, 0])),
     "unreachable_location", "scene.locations[5].position", "'kiosk' at [40.0, 0.0] lies outside the scene bounds",
     422),
    ("missing-bounds", "He walks to the bench.", _scene(_del("bounds")), "invalid_scene",
     "scene.bounds", "bounds", 422),
    ("bad-position", "He walks to the bench.", _scene(_set(["locations", 1, "position"], [1, 2, 3])),
     "invalid_scene", "scene.locations[1].position", "position", 422),
    ("bounds-inverted", "He walks to the bench.",
     _scene(_set(["bounds"], {"min": [10, 10], "max": [-10, -10]})), "invalid_scene", "scene.bounds",
     "below", 422),
    ("start-outside", "He walks to the bench.", _scene(_set(["start", "position"], [50, 0])),
     "invalid_scene", "scene.start.position", "outside", 422),
    ("obstacle-kind", "He walks to the bench.", _scene(_set(["obstacles", 0, "kind"], "blob")),
     "invalid_scene", "scene.obstacles[0]", "obstacles", 422),
    ("radius-negative", "He walks to the bench.", _scene(_set(["obstacles", 0, "radius"], -1)),
     "invalid_scene", "scene.obstacles[0].radius", "radius", 422),
    ("duplicate-name", "He walks to the bench.", _scene(_dup_alias), "invalid_scene",
     "scene.locations[1].aliases[3]", "also a name", 422),
    # a scene may name no places (the open floor, proto/v1/open_floor.py); going to one is the story's error
    ("no-locations", "He walks to the bench.", _scene(_set(["locations"], [])), "unknown_location",
     "story", "no named places", 422),
    ("negative-duration", "He dances for -5 seconds.", _scene(), "invalid_duration", "story",
     "positive", 422),
    ("zero-duration", "He waves for 0 seconds.", _scene(), "invalid_duration", "story", "positive", 422),
    ("absurd-hours", "He dances for 3 hours.", _scene(), "invalid_duration", "story", "limit", 422),
    ("absurd-seconds", "He walks to the bench in 100000 seconds.", _scene(), "invalid_duration",
     "story", "limit", 422),
    ("no-actions", "The sky is blue and the birds are singing.", _scene(), "no_actions", "story",
     "no movement", 422),
]
IDS = [c[0] for c in CASES]


@pytest.fixture(scope="module")
def small_scheduler() -> Scheduler:
    return Scheduler(SchedulerSettings(scheduler_max_story_chars=LIMIT))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_domain_errors(small_scheduler, case):
    _, story, scene, type_, field, text, status = case
    with pytest.raises(SchedulerError) as info:
        small_scheduler.plan(story, copy.deepcopy(scene))
    err = info.value
    assert (err.type, err.field, err.status) == (type_, field, status)
    assert text in err.message


def test_domain_bad_backend_and_vocabulary(small_scheduler):
    with pytest.raises(SchedulerError) as info:
        small_scheduler.plan("He bows.", _scene(), backend="gpt")  # type: ignore[arg-type]
    assert info.value.field == "backend"
    with pytest.raises(SchedulerError) as info:
        small_scheduler.plan("He bows.", _scene(), vocabulary="wave")  # type: ignore[arg-type]
    assert info.value.field == "vocabulary"
    with pytest.raises(SchedulerError) as info:
        small_scheduler.plan(None, _scene())  # type: ignore[arg-type]
    assert info.value.field == "story"


@pytest.fixture(scope="module")
def client(small_scheduler) -> TestClient:
    return TestClient(create_app(small_scheduler))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_http_errors(client, case):
    _, story, scene, type_, field, text, status = case
    resp = client.post("/v1/plan", json={"story": story, "scene": scene})
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"error"} and set(body["error"]) == {"type", "message", "field"}
    assert body["error"]["field"] == field
    # pydantic-level scene errors come from request validation, the rest from the domain
    assert body["error"]["type"] == type_
    if type_ != "invalid_scene":
        assert text in body["error"]["message"]


def test_http_request_shape_errors(client):
    resp = client.post("/v1/plan", json={"scene": _scene()})
    assert resp.status_code == 422 and resp.json()["error"]["field"] == "story"
    resp = client.post("/v1/plan", json={"story": "He bows.", "scene": _scene(), "backend": "x"})
    assert resp.status_code == 422 and resp.json()["error"]["field"] == "backend"
    resp = client.post("/v1/plan", content=b"{not json", headers={"content-type": "application/json"})
    assert resp.status_code == 422 and "error" in resp.json()
    resp = client.post("/v1/plan", json={"story": "He bows.", "scene": _scene(), "extra": 1})
    assert resp.status_code == 422 and resp.json()["error"]["field"] == "extra"


def test_http_ok_health_ready(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/readyz").json()["status"] == "ready"
    resp = client.post("/v1/plan", json={"story": "He walks to the bench and bows.", "scene": _scene()})
    assert resp.status_code == 200
    plan = resp.json()
    assert [s["action"] for s in plan["segments"]] == ["walk", "bow"]
    assert plan["backend"] == "rules" and plan["scene"] == "park" and plan["fps"] == 30.0
    spec = client.get("/openapi.json").json()
    assert "ErrorEnvelope" in json.dumps(spec["paths"]["/v1/plan"]["post"]["responses"])


CLI_CASES = [c for c in CASES if c[0] in (
    "empty", "unknown-location", "unreachable", "location-in-obstacle", "location-outside", "missing-bounds",
    "bad-position", "negative-duration", "absurd-hours", "no-actions")]


@pytest.mark.parametrize("case", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_errors(tmp_path, case):
    _, story, scene, type_, field, text, _ = case
    (tmp_path / "story.txt").write_text(story)
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    runner = CliRunner()
    result = runner.invoke(build_cli(), ["plan", str(tmp_path / "story.txt"), "--scene",
                                         str(tmp_path / "scene.json"), "--json"])
    assert result.exit_code == 2, result.output
    body = json.loads(result.stdout)
    assert body["error"]["type"] == type_ and body["error"]["field"] == field
    assert "error:" in result.stderr


def test_cli_too_long_and_unreadable(tmp_path, monkeypatch):
    monkeypatch.setenv("STORYMOTION_SCHEDULER_MAX_STORY_CHARS", "100")
    (tmp_path / "story.txt").write_text("He walks to the bench. " * 10)
    (tmp_path / "scene.json").write_text(json.dumps(_scene()))
    runner = CliRunner()
    args = ["plan", str(tmp_path / "story.txt"), "--scene", str(tmp_path / "scene.json"), "--json"]
    result = runner.invoke(build_cli(), args)
    assert result.exit_code == 2 and json.loads(result.stdout)["error"]["type"] == "story_too_long"
    (tmp_path / "story.txt").write_text("He bows.")
    (tmp_path / "bad.json").write_text("{nope")
    args[3] = str(tmp_path / "bad.json")
    result = runner.invoke(build_cli(), args)
    assert result.exit_code == 2 and json.loads(result.stdout)["error"]["type"] == "invalid_scene"
    args[1] = str(tmp_path / "missing.txt")
    result = runner.invoke(build_cli(), args)
    assert result.exit_code == 2 and json.loads(result.stdout)["error"]["field"] == "story"


def test_cli_plan_json_ok(tmp_path):
    runner = CliRunner()
    result = runner.invoke(build_cli(), ["plan", "examples/stories/park.txt", "--scene",
                                         "examples/scenes/park.json", "--json"])
    assert result.exit_code == 0, result.output
    plan = json.loads(result.stdout)
    assert 50 <= plan["duration_s"] <= 75


def test_busy_scenes_plan_and_too_complex_ones_are_refused_quickly(small_scheduler):
    import time

    busy = _scene()  # 256 tiny posts 0.5 m apart: valid, the graph is pruned to tangents
    busy["obstacles"] = [{"kind": "circle", "center": [-14 + 0.5 * (i % 57), -14 + 0.5 * (i // 57)],
                          "radius": 0.01} for i in range(256)]
    busy["locations"] = [{"name": "bench", "position": [14.5, 14.5]}]
    busy["start"]["position"] = [14.5, -14.5]
    t = time.perf_counter()
    plan = small_scheduler.plan("He walks to the bench.", busy)
    assert plan.segments[-1].location == "bench" and time.perf_counter() - t < 3.0

    forest = _scene()  # 256 trees far apart: 2048 graph corners, over the limit
    forest["bounds"] = {"min": [-200, -200], "max": [200, 200]}
    forest["obstacles"] = [{"kind": "circle", "center": [-160 + 20 * (i % 16), -160 + 20 * (i // 16)],
                            "radius": 0.5} for i in range(256)]
    huge = _scene()  # 3,000 polygon vertices
    huge["obstacles"] = [{"kind": "polygon", "points": [[0.001 * k, 0.0] for k in range(3000)]
                          + [[1.5, 0.5]]}]
    for scene in (forest, huge):
        t = time.perf_counter()
        with pytest.raises(SchedulerError) as info:
            small_scheduler.plan("He walks to the bench.", scene)
        assert info.value.field == "scene.obstacles" and info.value.type == "invalid_scene"
        assert time.perf_counter() - t < 2.0
