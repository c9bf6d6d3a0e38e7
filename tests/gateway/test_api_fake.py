"""The gateway's API on fake stages: formats, ordering, errors, streaming, cancellation."""

from __future__ import annotations

import json
import threading

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.encoders.binary import decode_message, read_records
from gateway.settings import GatewaySettings
from motioncore.bvh import read_bvh
from proto.v1.frames import FrameChunk
from proto.v1.gateway import DoneMessage, Frame, PickMessage, PlanMessage
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, fake_pipeline

STORY = "Walk to the gate. Walk on. Keep walking."  # 3 segments, 6 s, 180 frames at 30 fps


def client_for(pipeline=None, **settings) -> TestClient:
    app = create_app(GatewaySettings(**settings), pipeline=pipeline or fake_pipeline())
    return TestClient(app)


def body(**kw) -> dict:
    return {"story": STORY, "scene_name": "yard", **kw}


def ndjson(response) -> list[dict]:
    return [json.loads(line) for line in response.text.splitlines() if line.strip()]


def test_ndjson_stream_messages_in_order_with_exact_frame_count() -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=body())
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/x-ndjson")
    messages = ndjson(r)
    kinds = [m["type"] for m in messages]
    assert kinds[0] == "plan" and kinds[-1] == "done"
    plan = PlanMessage.model_validate(messages[0])
    assert plan.nframes == 180 and plan.fps == 30 and len(plan.skeleton.joint_names) == 5
    frames = [Frame.model_validate(f) for m in messages if m["type"] == "frames" for f in m["frames"]]
    assert [f.frame for f in frames] == list(range(180))
    assert frames[45].t == pytest.approx(1.5)
    assert all(len(f.rotations) == 5 for f in frames)
    # every segment's pick comes before its first frame
    seen_picks: set[int] = set()
    for m in messages:
        if m["type"] == "pick":
            seen_picks.add(PickMessage.model_validate(m).pick.segment_index)
        elif m["type"] == "frames":
            assert {f["segment"] for f in m["frames"]} <= seen_picks
    done = DoneMessage.model_validate(messages[-1])
    assert done.metrics.trajectory_error_m < 0.05  # the fake walks exactly along the plan
    assert [s.clip_id for s in done.sources] == [0, 1, 2]
    assert "Fake motion data" in done.attribution


def test_resampled_fps_changes_frame_count_and_times() -> None:
    with client_for() as client:
        messages = ndjson(client.post("/v1/generate", json=body(fps=60)))
    frames = [f for m in messages if m["type"] == "frames" for f in m["frames"]]
    assert messages[0]["nframes"] == 360 and len(frames) == 360
    assert frames[-1]["t"] == pytest.approx(359 / 60)
    # root moves at 1 m/s along z in the fake: the resampled root follows
    assert frames[121]["root"][2] == pytest.approx(121 / 60, abs=1e-4)


def test_sse_events() -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=body(format="sse"))
    assert r.headers["content-type"].startswith("text/event-stream")
    events = [e for e in r.text.split("\n\n") if e.strip()]
    assert events[0].startswith("event: plan\ndata: {")
    assert events[-1].startswith("event: done\n")
    data = json.loads(events[1].split("data: ", 1)[1])
    assert data["type"] in ("pick", "frames")


def test_bvh_header_first_then_frames_matching_the_plan() -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=body(format="bvh"))
    assert r.status_code == 200
    assert r.text.startswith("HIERARCHY")
    bvh = read_bvh(r.text)
    assert bvh.nframes == 180 and bvh.frame_time == pytest.approx(1 / 30)
    assert [j.name for j in bvh.joints] == ["Hips", "LeftFoot", "LeftToe", "RightFoot", "RightToe"]


def test_binary_records_decode_to_frame_chunks() -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=body(format="binary"))
    assert r.headers["content-type"] == "application/octet-stream"
    items = [decode_message(p) for p in read_records(r.content)]
    chunks = [i for i in items if isinstance(i, FrameChunk)]
    assert items[0]["type"] == "plan" and items[-1]["type"] == "done"
    assert sum(c.nframes for c in chunks) == 180 and chunks[0].rotations.shape[1:] == (5, 4)


def test_json_result_has_everything() -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=body(format="json", scene=SCENE.model_dump(), scene_name=None))
    result = r.json()
    assert r.status_code == 200
    assert len(result["frames"]) == result["nframes"] == 180
    assert len(result["picks"]) == 3 and result["metrics"]["foot_sliding_mps"] >= 0


@pytest.mark.parametrize(
    ("payload", "status", "field"),
    [
        # both (neither: the open floor)
        ({"story": STORY, "scene": SCENE.model_dump(), "scene_name": "yard"}, 422, None),
        ({"story": STORY, "scene_name": "moon"}, 404, "scene_name"),
        ({"story": STORY, "scene_name": "yard", "fps": 0}, 422, "fps"),
        ({"story": STORY, "scene_name": "yard", "format": "gif"}, 422, "format"),
        ({"story": "", "scene_name": "yard"}, 422, "story"),
        ({"story": "   ", "scene_name": "yard"}, 422, "story"),
        ({"story": "x" * 30_000, "scene_name": "yard"}, 413, "story"),
        ({"story": "We explode.", "scene_name": "yard"}, 422, "story"),  # the scheduler's domain error
        ({"story": STORY, "scene_name": "yard", "blend_method": "nope"}, 422, "blend_method"),
        ({"story": STORY, "scene_name": "yard", "seed": -1}, 422, "seed"),
        ({"story": STORY, "scene": {"name": "x"}}, 422, "scene.bounds"),
    ],
)
def test_bad_input_is_a_4xx_naming_the_field(payload: dict, status: int, field: str | None) -> None:
    with client_for() as client:
        r = client.post("/v1/generate", json=payload)
    assert r.status_code == status, r.text
    error = r.json()["error"]
    assert set(error) == {"type", "message", "field"} and error["message"]
    if field is not None:
        assert error["field"] == field


def test_first_frame_leaves_before_the_last_segment_is_blended() -> None:
    gate = threading.Event()  # the fake blender waits on it before the last segment
    blender = FakeBlender(gate=gate)
    with client_for(fake_pipeline(blender=blender)) as client:
        with client.stream("POST", "/v1/generate", json=body()) as r:
            lines = r.iter_lines()
            plan = json.loads(next(lines))
            blender.last_segment = len(plan["plan"]["segments"]) - 1
            for line in lines:
                if json.loads(line)["type"] == "frames":
                    break
            gate.set()
            rest = [json.loads(line) for line in lines if line]
    assert rest[-1]["type"] == "done"
    assert not blender.gate_timed_out


def test_results_carry_the_segment_times_as_generated() -> None:
    # every locomotion segment takes 1.5x its planned frames (a slow arrival)
    with client_for(fake_pipeline(matcher=FakeMatcher(stretch=1.5))) as client:
        lines = [json.loads(x) for x in client.post("/v1/generate", json=body()).text.splitlines() if x]
        bvh = client.post("/v1/generate", json={**body(), "format": "bvh"}).text
        whole = client.post("/v1/generate", json={**body(), "format": "json"}).json()
    plan_msg, done = lines[0], lines[-1]
    assert plan_msg["timing"] == "planned"  # streamed: the estimate first, the truth in done
    frames = [f for m in lines if m["type"] == "frames" for f in m["frames"]]
    timeline = done["timeline"]
    segments = done["plan"]["segments"]
    assert len(frames) == done["nframes"] == timeline[-1]["stop_frame"] > plan_msg["nframes"]
    # the whole-result formats are made after every pick: their plan and count are as generated
    assert f"Frames: {done['nframes']}" in bvh
    assert whole["nframes"] == done["nframes"] and whole["plan"] == done["plan"] and whole["timeline"] == timeline
    for seg, t in zip(segments, timeline, strict=True):
        assert seg["start_s"] == pytest.approx(t["start_s"]) and seg["end_s"] == pytest.approx(t["end_s"])
        planned = t["planned_end_s"] - t["planned_start_s"]
        took = t["end_s"] - t["start_s"]
        assert took == pytest.approx(planned * (1.5 if seg["kind"] == "locomotion" else 1.0), abs=0.05)
        assert {f["segment"] for f in frames[t["start_frame"] : t["stop_frame"]]} == {t["index"]}


def test_websocket_streams_then_closes_and_reports_errors() -> None:
    with client_for() as client:
        with client.websocket_connect("/v1/stream") as ws:
            ws.send_text(json.dumps(body()))
            messages = []
            while True:
                m = json.loads(ws.receive_text())
                messages.append(m)
                if m["type"] in ("done", "error"):
                    break
        assert messages[0]["type"] == "plan" and messages[-1]["type"] == "done"
        assert sum(len(m["frames"]) for m in messages if m["type"] == "frames") == 180
        with client.websocket_connect("/v1/stream") as ws:
            ws.send_text(json.dumps({"story": STORY, "scene_name": "yard", "fps": -3}))
            m = json.loads(ws.receive_text())
        assert m["type"] == "error" and m["error"]["field"] == "fps"


def test_websocket_client_closing_stops_generation() -> None:
    matcher, blender = FakeMatcher(delay_s=0.01, repeat=20), FakeBlender()
    pipeline = fake_pipeline(matcher=matcher, blender=blender)
    long_story = ". ".join(["Walk"] * 100)  # 200 s
    with client_for(pipeline) as client:
        with client.websocket_connect("/v1/stream") as ws:
            ws.send_text(json.dumps(body(story=long_story)))
            while json.loads(ws.receive_text())["type"] != "frames":
                pass
        assert matcher.closed.wait(5) and blender.closed.wait(5)
    assert matcher.made < 2000 and pipeline.counters.active == 0 and pipeline.counters.cancelled == 1


def test_meta_endpoints() -> None:
    with client_for() as client:
        assert client.get("/healthz").json() == {"status": "ok"}
        assert client.get("/readyz").json()["status"] == "ok"
        assert client.get("/v1/scenes").json() == ["open-floor", "yard"]  # the open floor: every server's
        assert client.get("/v1/scenes/yard").json()["name"] == "yard"
        r = client.get("/v1/scenes/moon")
        assert r.status_code == 404 and r.json()["error"]["field"] == "name"
        assert client.get("/v1/skeleton").json()["joint_names"][0] == "Hips"
        assert client.get("/").status_code == 200


def test_openapi_declares_the_envelope_and_stream_media_types() -> None:
    with client_for() as client:
        spec = client.get("/openapi.json").json()
    op = spec["paths"]["/v1/generate"]["post"]
    assert {
        "application/x-ndjson",
        "text/event-stream",
        "application/x-bvh",
        "application/octet-stream",
        "application/json",
    } <= set(op["responses"]["200"]["content"])
    for code in ("422", "503"):
        assert op["responses"][code]["content"]["application/json"]["schema"]["$ref"].endswith("ErrorEnvelope")


def test_both_backends_get_retrievals_vocabulary_once() -> None:
    # the LLM chooses among the captions; the rules parser reads their verbs (open vocabulary)
    seen = []

    class Recording(FakeMatcher):
        def vocabulary(self) -> list[str]:
            seen.append(1)
            return ["walk", "run"]

    pipeline = fake_pipeline(matcher=Recording())
    scheduler = pipeline.stages.scheduler._scheduler
    plans = []
    original = scheduler.plan

    def plan(story, scene, backend="rules", vocabulary=None):
        plans.append((backend, vocabulary))
        return original(story, scene, backend, vocabulary)

    scheduler.plan = plan
    with client_for(pipeline) as client:
        for _ in range(2):
            assert client.post("/v1/generate", json=body(backend="llm")).status_code == 200
        assert client.post("/v1/generate", json=body()).status_code == 200
    assert plans == [("llm", ["walk", "run"]), ("llm", ["walk", "run"]), ("rules", ["walk", "run"])]
    assert seen == [1]
