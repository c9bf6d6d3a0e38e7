"""A hostile-input corpus against the gateway, made in code: every case is a clear 4xx
(or 503 deadline_exceeded, for work the deadline cut) within the request's deadline, nothing
keeps running after it, and the gateway still serves.

Cases: looping and deep trees (GLB and BVH rigs), huge counts (joints, locations, obstacles,
batch), NaN and inf wherever a number goes, control characters in names, oversize and binary
WebSocket messages, a socket that never speaks, DNS-rebinding Host headers, CPU-bound work
past the deadline. The jobs' Redis-backed cases are in tests/jobs/test_hostile_jobs.py.
"""

from __future__ import annotations

import base64
import json
import threading
import time

import httpx
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from gateway.app import create_app
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from motioncore import budget
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db, fake_pipeline
from tests.golden import golden

STORY = "Walk to the gate. Walk on."
DEADLINE_S = 20.0  # GatewaySettings.stage_deadline_s: every answer comes well within it


def _body(**kw: object) -> dict:
    return {"story": STORY, "scene_name": "yard", **kw}


@pytest.fixture(scope="module")
def fake_client():
    with TestClient(create_app(GatewaySettings(), pipeline=fake_pipeline())) as c:
        yield c


def _clear_4xx(r: httpx.Response, case: str, field: str | None = "", elapsed: float = 0.0) -> dict:
    assert 400 <= r.status_code < 500, (case, r.status_code, r.text[:300])
    error = r.json()["error"]
    assert error["type"] and error["message"], case
    if field != "":
        assert error["field"] == field or (field and (error["field"] or "").startswith(field)), (case, error)
    assert "Traceback" not in r.text and "Error(" not in error["message"], (case, error)
    assert elapsed < DEADLINE_S, (case, elapsed)
    return error


# ------------------------------------------------------------------------------ NaN, inf, counts

def _scene(**kw: object) -> dict:
    return {**SCENE.model_dump(mode="json"), **kw}


NUMBER_CASES: dict[str, tuple[dict, str]] = {}
for bad in ("NaN", "Infinity", "-Infinity", "1e999"):
    NUMBER_CASES.update({
        f"fps={bad}": ({"fps": bad}, "fps"),
        f"seed={bad}": ({"seed": bad}, "seed"),
        f"start.position={bad}": ({"scene_name": None, "scene": _scene(start={"position": [bad, 0], "facing": 0})},
                                  "scene.start.position"),
        f"start.facing={bad}": ({"scene_name": None, "scene": _scene(start={"position": [0, 0], "facing": bad})},
                                "scene.start.facing"),
        f"location={bad}": ({"scene_name": None, "scene": _scene(locations=[{"name": "gate", "position": [0, bad]}])},
                            "scene.locations[0].position"),
        f"bounds={bad}": ({"scene_name": None, "scene": _scene(bounds={"min": [bad, -50], "max": [50, 500]})},
                          "scene.bounds"),
        f"circle radius={bad}": ({"scene_name": None, "scene": _scene(obstacles=[
            {"kind": "circle", "center": [5, 5], "radius": bad}])}, "scene.obstacles[0]"),
        f"polygon point={bad}": ({"scene_name": None, "scene": _scene(obstacles=[
            {"kind": "polygon", "points": [[1, 1], [2, bad], [3, 1]]}])}, "scene.obstacles[0]"),
    })


@pytest.mark.parametrize("case", sorted(NUMBER_CASES))
def test_nan_and_inf_wherever_a_number_goes(fake_client: TestClient, case: str) -> None:
    extra, field = NUMBER_CASES[case]
    # NaN / Infinity are not JSON: sent as the tokens Python's json writes for them
    raw = json.dumps(_body(**extra)).replace('"NaN"', "NaN").replace('"Infinity"', "Infinity")
    raw = raw.replace('"-Infinity"', "-Infinity").replace('"1e999"', "1e999")
    started = time.monotonic()
    r = fake_client.post("/v1/generate", content=raw, headers={"Content-Type": "application/json"})
    _clear_4xx(r, case, field, time.monotonic() - started)


HUGE_COUNTS = {
    "locations": {"scene_name": None, "scene": _scene(locations=[
        {"name": f"place {i}", "position": [0, i * 0.01]} for i in range(300)])},
    "obstacles": {"scene_name": None, "scene": _scene(obstacles=[
        {"kind": "circle", "center": [10 + i * 0.01, 10], "radius": 0.001} for i in range(600)])},
    "vertices": {"scene_name": None, "scene": _scene(obstacles=[
        {"kind": "polygon", "points": [[20 + k * 1e-3, 20 + (k % 2) * 1e-3] for k in range(3000)]}
        for _ in range(3)])},
    "story": {"story": "He walks. " * 3000},
    "aliases": {"scene_name": None, "scene": _scene(locations=[
        {"name": "gate", "position": [0, 10], "aliases": [f"alias {i}" for i in range(5000)]}])},
    "description": {"scene_name": None, "scene": _scene(description="x" * 100_000)},
}


@pytest.mark.parametrize("case", sorted(HUGE_COUNTS))
def test_huge_counts_are_a_413_or_422_naming_the_field(fake_client: TestClient, case: str) -> None:
    started = time.monotonic()
    r = fake_client.post("/v1/generate", json=_body(**HUGE_COUNTS[case]))
    error = _clear_4xx(r, case, "", time.monotonic() - started)
    assert r.status_code in (413, 422) and error["field"], (case, error)


@pytest.mark.parametrize("name", ["gate\x00", "gate\x1b[2J", "line\nbreak", "tab\there", "\u202egate"])
def test_control_characters_in_names_are_refused(fake_client: TestClient, name: str) -> None:
    scene = _scene(locations=[{"name": name, "position": [0, 10]}])
    r = fake_client.post("/v1/generate", json=_body(scene_name=None, scene=scene))
    _clear_4xx(r, repr(name), "scene.locations[0].name")
    scene = _scene(name=name)
    r = fake_client.post("/v1/generate", json=_body(scene_name=None, scene=scene))
    _clear_4xx(r, repr(name), "scene.name")


def test_an_oversize_body_is_a_413_on_every_route(fake_client: TestClient) -> None:
    big = b'{"story": "' + b"a" * (1_100_000) + b'"}'
    for path in ("/v1/generate", "/v1/jobs"):
        r = fake_client.post(path, content=big, headers={"Content-Type": "application/json"})
        assert r.status_code == 413 and r.json()["error"]["type"] == "request_too_large", (path, r.text[:200])


# ------------------------------------------------------------------------------ WebSocket

def _ws_error(ws) -> dict:
    m = json.loads(ws.receive_text())
    assert m["type"] == "error", m
    return m["error"]


def test_the_websocket_message_is_held_to_the_body_limit(fake_client: TestClient) -> None:
    with fake_client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps(_body(story="a" * 1_100_000)))
        error = _ws_error(ws)
    assert error["type"] == "request_too_large"
    with fake_client.websocket_connect("/v1/stream") as ws:  # still serves
        ws.send_text(json.dumps(_body()))
        assert json.loads(ws.receive_text())["type"] == "plan"


def test_a_binary_websocket_frame_is_a_clear_error_not_a_traceback(fake_client: TestClient) -> None:
    with fake_client.websocket_connect("/v1/stream") as ws:
        ws.send_bytes(json.dumps(_body()).encode())
        error = _ws_error(ws)
    assert error["type"] == "bad_request" and "text message" in error["message"]


def test_a_socket_that_never_speaks_is_released(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("STORYMOTION_FIRST_MESSAGE_TIMEOUT_S", "0.3")
    with TestClient(create_app(GatewaySettings(), pipeline=fake_pipeline())) as client:
        started = time.monotonic()
        with client.websocket_connect("/v1/stream") as ws:
            error = _ws_error(ws)
            with pytest.raises(WebSocketDisconnect):
                ws.receive_text()
        assert error["type"] == "request_timeout" and time.monotonic() - started < 5


# ------------------------------------------------------------------------------ Host header

async def test_open_mode_refuses_a_rebound_host_name() -> None:
    app = create_app(GatewaySettings(), pipeline=fake_pipeline())
    transport = httpx.ASGITransport(app=app, client=("127.0.0.1", 50123))
    async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1:8000") as c:
        assert (await c.get("/v1/scenes")).status_code == 200
        assert (await c.get("/v1/scenes", headers={"Host": "localhost:8000"})).status_code == 200
        assert (await c.get("/v1/scenes", headers={"Host": "[::1]:8000"})).status_code == 200
        for host in ("attacker.example", "attacker.example:8000", "127.0.0.1.attacker.example"):
            r = await c.get("/v1/scenes", headers={"Host": host})
            assert r.status_code == 403 and r.json()["error"]["field"] == "Host", (host, r.text)


# ------------------------------------------------------------------------------ the deadline

class SpinningScheduler(FakeScheduler):
    """Plans for ever, looking at the time budget as the real planner's loops do."""

    def __init__(self) -> None:
        self.stopped = threading.Event()

    def plan(self, story, scene, backend="rules", vocabulary=None):
        try:
            while True:
                budget.check("planning")
                sum(range(1000))
        finally:
            self.stopped.set()


def test_cpu_bound_work_past_the_deadline_is_stopped_and_answered() -> None:
    scheduler = SpinningScheduler()
    stages = Stages(InProcessScheduler(scheduler), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    settings = GatewaySettings(stage_deadline_s=0.5)
    pipeline = Pipeline(stages, fake_db(), settings, SceneStore({"yard": SCENE}))
    with TestClient(create_app(settings, pipeline=pipeline)) as client:
        started = time.monotonic()
        r = client.post("/v1/generate", json=_body())
        took = time.monotonic() - started
        assert r.status_code == 503 and r.json()["error"]["type"] == "deadline_exceeded", r.text
        assert "scheduler" in r.json()["error"]["message"] and int(r.headers["Retry-After"]) >= 1
        assert took < 3.0 and scheduler.stopped.is_set()  # the work stopped with the answer


# ------------------------------------------------------------------------------ rigs (real pipeline)

@pytest.fixture(scope="module")
def real_client(real_pipeline):
    with TestClient(create_app(GatewaySettings(), pipeline=real_pipeline)) as c:
        yield c


def _flat_bvh(njoints: int, name: str = "j") -> str:
    mannequin = (GatewaySettings().rigs_dir / "mannequin.bvh").read_text()
    head, motion = mannequin.split("MOTION\n")
    at = head.index("CHANNELS")
    at = head.index("\n", at) + 1
    kids = "".join(f"JOINT {name}{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}}\n"
                   for k in range(njoints))
    lines = motion.split("\n")
    rows = [" ".join(r.split()[:6] + ["0"] * (3 * njoints) + r.split()[6:]) for r in lines[2:] if r.strip()]
    return head[:at] + kids + head[at:] + "MOTION\n" + "\n".join(lines[:2] + rows) + "\n"


def test_hostile_rigs_are_422s_within_the_deadline(real_client: TestClient) -> None:
    from tests.motioncore.test_glb import looping_rig_glbs

    cases: dict[str, dict] = {
        "bvh 10,000 joints": {"bvh": _flat_bvh(10_000)},
        "bvh 3,000 deep": {"bvh": "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n" + "JOINT d\n{\nOFFSET 0 1 0\n" * 3000
                           + "}\n" * 3001 + "MOTION\nFrames: 1\nFrame Time: 0.03\n\n"},
        "bvh control character": {"bvh": _flat_bvh(2, name="j\x07")},
        "bvh NaN offset": {"bvh": _flat_bvh(2).replace("OFFSET 0 1 0", "OFFSET 0 nan 0", 1)},
        **{f"glb {k}": {"glb_base64": base64.b64encode(v).decode()} for k, v in looping_rig_glbs().items()},
    }
    for case, rig in cases.items():
        started = time.monotonic()
        r = real_client.post("/v1/generate", json={**golden.REQUEST, "format": "bvh", "rig": rig})
        took = time.monotonic() - started
        error = _clear_4xx(r, case, "", took)
        assert r.status_code == 422 and error["field"] in ("rig.bvh", "rig.glb_base64"), (case, error)
        assert took < 2.0, (case, took)
    assert real_client.post("/v1/generate", json={**golden.REQUEST, "format": "bvh"}).status_code == 200
