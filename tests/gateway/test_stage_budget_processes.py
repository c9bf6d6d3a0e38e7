"""The request's deadline through the three real stage processes (`storymotion service
scheduler|retrieval|blender`, the distributed shape of `make up`): each stage runs its CPU-bound
work under the deadline the gateway sends (proto.v1.deadline), answers 503 deadline_exceeded
past it (the embedded shape's error), and stops: its process is idle right after the answer.
Before, a stage kept computing a request the gateway had given up on until it ended.

About 30-60 s on a busy 2-core machine (the stages load the database, the index and the
models in their own processes)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from gateway.app import create_app
from gateway.errors import DeadlineExceeded
from gateway.pipeline.deadline import stage_deadline
from gateway.pipeline.http import HttpRetrieval
from gateway.settings import GatewaySettings
from proto.v1.deadline import DEADLINE_HEADER
from proto.v1.plan import Plan, Scene
from runtime.localnet import free_port
from tests.conftest import DB_DIR

ROOT = Path(__file__).resolve().parents[2]
STAGES = ("scheduler", "retrieval", "blender")
TICKS = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def idle_after(pid: int, wait_s: float = 1.0) -> float:
    """CPU seconds the process uses in the `wait_s` after now (near 0: it stopped working)."""
    before = cpu_s(pid)
    time.sleep(wait_s)
    return cpu_s(pid) - before


@pytest.fixture(scope="module")
def stages(motion_db, tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, tuple[str, int]]]:
    """The three stage services as processes on free loopback ports: name -> (url, pid)."""
    logs = tmp_path_factory.mktemp("stages")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "STORYMOTION_DB_DIR": str(DB_DIR)}
    env.pop("STORYMOTION_SERVICE_TOKEN", None)
    procs: dict[str, tuple[subprocess.Popen, str]] = {}
    try:
        for name in STAGES:
            port = free_port()
            log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - the process holds it; closed with it
            proc = subprocess.Popen([sys.executable, "-m", "storymotion.cli", "service", name, "--port", str(port)],
                                    cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
            log.close()
            procs[name] = (proc, f"http://127.0.0.1:{port}")
        deadline = time.monotonic() + 300
        for name, (proc, url) in procs.items():
            while True:
                try:
                    if httpx.get(url + "/readyz", timeout=2).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if proc.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"the {name} service did not become ready:\n"
                                + (logs / f"{name}.log").read_text()[-3000:])
                time.sleep(0.3)
        yield {name: (url, proc.pid) for name, (proc, url) in procs.items()}
    finally:
        for proc, _ in procs.values():
            proc.terminate()
        for proc, _ in procs.values():
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


def _gateway(stages: dict[str, tuple[str, int]], motion_db, deadline_s: float) -> TestClient:
    settings = GatewaySettings(gateway_mode="distributed", stage_deadline_s=deadline_s, retries=0,
                               **{f"{name}_url": url for name, (url, _) in stages.items()})
    return TestClient(create_app(settings, db=motion_db))


def _maze(name: str, shift: float) -> dict:
    """78 small squares on a grid and one 10 m square whose sides are cut into 400 collinear
    edges each (1,912 obstacle edges and about 950 path-graph corners, under the planner's
    limits): planning a walk across it costs about 6 s of CPU, nearly all of it in the path
    planner's budget-checked loops; `shift` makes each scene new to the scheduler's cache of scene graphs."""
    side, n, obstacles = 60.0, 78, []
    k = 9
    for i in range(n):
        x, z = -side / 2 + (i % k + 0.5) * side / k + shift, -side / 2 + (i // k + 0.5) * side / k
        r = 0.3 + 0.2 * ((i * 7) % 10) / 10
        square = [[x - r, z - r], [x + r, z - r], [x + r, z + r], [x - r, z + r]]
        obstacles.append({"kind": "polygon", "points": square})
    corners = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
    sides = list(zip(corners, corners[1:] + corners[:1], strict=True))
    ring = [[a[0] + (b[0] - a[0]) * j / 400, a[1] + (b[1] - a[1]) * j / 400] for a, b in sides for j in range(400)]
    obstacles.append({"kind": "polygon", "points": ring})
    return {"name": name, "bounds": {"min": [-side / 2 - 2, -side / 2 - 2], "max": [side / 2 + 2, side / 2 + 2]},
            "start": {"position": [-side / 2 - 1, -side / 2 - 1], "facing": 0},
            "locations": [{"name": "far corner", "position": [side / 2 + 1, side / 2 + 1]}], "obstacles": obstacles}


STORY = "He walks to the far corner."


def test_the_scheduler_process_stops_planning_at_the_gateways_deadline(stages, motion_db) -> None:
    url, pid = stages["scheduler"]
    with _gateway(stages, motion_db, 20.0) as warm:  # loads spaCy in the stage, the encoders here
        assert warm.post("/v1/generate", json={"story": "He walks to the fountain.", "scene_name": "park",
                                               "format": "json"}).status_code == 200
    # the stage alone, given 2 s: it stops there (the maze takes about twice that), and says so
    started = time.monotonic()
    direct = httpx.post(url + "/v1/plan", json={"story": STORY, "scene": _maze("maze-a", 0.0)},
                        headers={DEADLINE_HEADER: "2000"}, timeout=60)
    alone = time.monotonic() - started
    assert direct.status_code == 503 and direct.json()["error"]["type"] == "deadline_exceeded", direct.text
    assert 2.0 <= alone < 4.0, alone
    # through the gateway, whose deadline is well under what the maze takes
    deadline_s = 1.5
    with _gateway(stages, motion_db, deadline_s) as gateway:
        started = time.monotonic()
        r = gateway.post("/v1/generate", json={"story": STORY, "scene": _maze("maze-b", 0.05), "format": "json"})
        took = time.monotonic() - started
        assert idle_after(pid) < 0.25  # nothing keeps running after the answer
    assert r.status_code == 503 and int(r.headers["Retry-After"]) >= 1, r.text
    error = r.json()["error"]
    assert error["type"] == "deadline_exceeded", error
    assert error["message"].startswith("the scheduler stage's work (planning paths through the scene) took longer "
                                       "than this request's deadline and was stopped"), error
    assert took < deadline_s + 2.0, took  # margin: the work before the deadline starts, on a busy machine
    # and the stage still serves
    again = httpx.post(url + "/v1/plan", json={"story": "He waves."}, timeout=60)
    assert again.status_code == 200, again.text


def _long_plan(segments: int) -> Plan:
    """A plan of many 0.1 s waves: retrieval checks and resamples each before its first pick
    (about 1.9 s of CPU for 10,000 here, with the 2.8 MB body's decoding)."""
    segs = [{"index": i, "text": "wave the right hand", "kind": "action", "action": "wave-right-hand",
             "start_s": round(i * 0.1, 6), "end_s": round((i + 1) * 0.1, 6), "path": [[0.0, 0.0]], "facing": [0.0],
             "duration_source": "default"} for i in range(segments)]
    return Plan(scene="open-floor", duration_s=round(segments * 0.1, 6), start_position=[0.0, 0.0], start_facing=0.0,
                backend="rules", segments=segs)


def test_the_retrieval_process_stops_before_its_first_pick_at_the_deadline(stages) -> None:
    url, pid = stages["retrieval"]
    client = HttpRetrieval(url, GatewaySettings(retries=0, read_timeout_s=30.0))
    try:
        client.match(_long_plan(3), seed=0).close()  # no deadline: loads the text model on its first pick
        with stage_deadline(5.0):
            client.match(_long_plan(3), seed=0).close()  # a short plan is matched within a deadline
        long = _long_plan(10_000)  # made before the deadline starts (0.8 s of validation)
        started = time.monotonic()
        client.match(long, seed=0).close()  # how long reading it takes on this machine, without a deadline
        reading_s = time.monotonic() - started
        # the stage is given 3/4 of the deadline: half of what reading the plan takes
        allowed = 2.0 * reading_s / 3.0
        started = time.monotonic()
        with pytest.raises(DeadlineExceeded) as cut, stage_deadline(allowed):
            client.match(long, seed=0)
        took = time.monotonic() - started
        assert idle_after(pid) < 0.25
    finally:
        client.close()
    assert cut.value.status == 503 and cut.value.message.startswith(
        "the retrieval stage's work (reading the plan) took longer than this request's deadline"), cut.value.message
    assert took < allowed + 1.0, (took, allowed)


def test_the_blender_process_stops_before_its_first_frames_at_the_deadline(stages) -> None:
    url, pid = stages["blender"]
    pick = None
    retrieval = HttpRetrieval(stages["retrieval"][0], GatewaySettings(retries=0))
    try:
        picks = retrieval.match(_long_plan(1), seed=0)
        pick = next(iter(picks))
        picks.close()
    finally:
        retrieval.close()
    segment = json.dumps({"type": "segment", "segment": {"clip": pick.clip.model_dump(mode="json"),
                                                          "segment_index": 0}})
    ws_url = url.replace("http://", "ws://") + "/v1/blend/stream"
    replies = []
    for header in ("30000", "50"):  # a deadline it meets, then one that has passed when the segment comes
        with connect(ws_url, additional_headers={DEADLINE_HEADER: header}, open_timeout=10) as ws:
            ws.send(json.dumps({"type": "start", "method": "inertialization", "transition_frames": 10}))
            time.sleep(0.3)
            ws.send(segment)
            ws.send(json.dumps({"type": "end"}))
            messages = [ws.recv(timeout=10)]
            while isinstance(messages[-1], bytes):  # frames, up to the text message that ends the stream
                messages.append(ws.recv(timeout=10))
            replies.append(messages)
    assert isinstance(replies[0][0], bytes) and json.loads(replies[0][-1])["type"] == "done"
    assert len(replies[1]) == 1  # no frame
    refused = json.loads(replies[1][0])
    assert refused["status"] == 503 and refused["error"]["type"] == "deadline_exceeded", refused
    assert refused["error"]["message"].startswith("the blender stage's work (blending"), refused
    assert idle_after(pid, 0.5) < 0.2


def test_a_scene_the_stage_refuses_is_still_its_4xx(stages) -> None:
    """The header changes nothing for an answer within the deadline."""
    url, _ = stages["scheduler"]
    scene = Scene.model_validate(_maze("walled", 0.0)).model_dump()
    scene["locations"][0]["position"] = [500.0, 500.0]
    r = httpx.post(url + "/v1/plan", json={"story": STORY, "scene": scene}, headers={DEADLINE_HEADER: "20000"},
                   timeout=60)
    assert 400 <= r.status_code < 500 and r.json()["error"]["field"], r.text
