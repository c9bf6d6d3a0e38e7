"""The real pipeline (scheduler, retrieval, blender), embedded and distributed over HTTP.

Loaded once per session (about 10-20 s on the shared CPU). The distributed shape runs each
stage's own FastAPI app on a loopback port, around the same loaded domain objects, with the
gateway reaching them through the HTTP clients; both shapes must give the same output.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.encoders import ENCODERS
from gateway.pipeline.factory import build_pipeline, http_stages
from gateway.settings import GatewaySettings
from motioncore.bvh import read_bvh
from proto.v1.gateway import DoneMessage, GenerateRequest, PlanMessage
from tests.gateway.servers import serve

ROOT = Path(__file__).resolve().parents[2]
STORY = (ROOT / "examples" / "stories" / "park.txt").read_text()
SHORT = "He walks to the fountain. He waves his right hand for three seconds. Then he runs to the bench."


_METHOD: list[str] = []


def method(pipeline) -> str:
    """The model if its checkpoint is loaded, else a classical transition (same for every shape)."""
    if not _METHOD:
        blender = pipeline.stages.blender._blender
        _METHOD.append("pmt" if "pmt" in blender.models else "inertialization")
    return _METHOD[0]


def messages(pipeline, **kw) -> list[dict]:
    request = GenerateRequest(**{"story": SHORT, "scene_name": "park", "blend_method": method(pipeline), **kw})
    with pipeline.start(request) as generation:
        return [json.loads(line) for line in b"".join(ENCODERS["ndjson"](generation)).splitlines()]


def test_embedded_stream_is_complete_and_streams_before_the_last_pick(real_pipeline, motion_db) -> None:
    out = messages(real_pipeline, story=STORY)
    plan = PlanMessage.model_validate(out[0])
    kinds = [m["type"] for m in out]
    assert kinds[-1] == "done"
    frames = [f for m in out if m["type"] == "frames" for f in m["frames"]]
    done = DoneMessage.model_validate(out[-1])
    # streamed: the plan message has the plan's estimate, done the motion as generated
    assert plan.timing == "planned" and abs(plan.nframes - len(frames)) < 0.1 * len(frames)
    assert done.plan is not None and len(frames) == done.nframes == round(done.plan.duration_s * 30)
    assert [f["frame"] for f in frames] == list(range(len(frames)))
    assert all(t.arrived for t in done.timeline if t.arrived is not None)
    assert plan.skeleton.joint_names == list(motion_db.skeleton.joint_names)
    assert all(len(f["rotations"]) == motion_db.skeleton.njoints for f in frames[::97])
    # frames leave before the last segment is matched
    assert kinds.index("frames") < len(kinds) - 1 - kinds[::-1].index("pick")
    picks = [m["pick"] for m in out if m["type"] == "pick"]
    assert {p["segment_index"] for p in picks} == set(range(len(plan.plan.segments)))
    done = DoneMessage.model_validate(out[-1])
    assert done.sources and "CC BY-NC" in done.attribution
    assert all(s.licence and "NonCommercial" in s.licence for s in done.sources)
    for value in done.metrics.model_dump().values():
        assert 0 <= value < 50


def test_first_frame_time_does_not_grow_with_story_length(real_pipeline) -> None:
    def first_frame_s(story: str) -> float:
        times = []
        for _ in range(3):
            request = GenerateRequest(story=story, scene_name="park", blend_method=method(real_pipeline))
            # this process's CPU time, not the wall clock: other jobs on a shared machine do not count
            t0 = time.process_time()
            with real_pipeline.start(request) as generation:
                next(kind for kind, _ in generation.events() if kind == "frames")
                times.append(time.process_time() - t0)
        return sorted(times)[1]

    short, long = first_frame_s(SHORT), first_frame_s(" ".join([STORY] * 8))  # ~8 min of motion
    assert long < 2 * short + 0.3, (short, long)


def test_bvh_has_the_database_joints_and_the_plans_frame_count(real_pipeline, motion_db) -> None:
    request = GenerateRequest(story=SHORT, scene_name="park", format="bvh", blend_method=method(real_pipeline), fps=24)
    with real_pipeline.start(request) as generation:
        bvh = read_bvh(b"".join(ENCODERS["bvh"](generation)).decode())
        assert bvh.nframes == generation.nframes == round(generation.plan.duration_s * 24)
    assert [j.name for j in bvh.joints] == list(motion_db.skeleton.joint_names)
    assert bvh.frame_time == pytest.approx(1 / 24)


@pytest.mark.parametrize(
    ("patch", "status", "field"),
    [
        ({"story": "He walks to the moon."}, 422, "story"),
        ({"blend_method": "teleport"}, 422, "blend_method"),
        ({"scene_name": "mars"}, 404, "scene_name"),
    ],
)
def test_real_stages_reject_bad_input_with_a_4xx(real_pipeline, patch: dict, status: int, field: str) -> None:
    with TestClient(create_app(GatewaySettings(), pipeline=real_pipeline)) as client:
        r = client.post("/v1/generate", json={"story": SHORT, "scene_name": "park", **patch})
    assert r.status_code == status, r.text
    assert r.json()["error"]["field"] == field


@contextmanager
def distributed(real_stages, motion_db) -> Iterator[object]:
    """The three stage services on loopback ports, and a pipeline that reaches them over HTTP."""
    from services.blender.app import create_app as blender_app
    from services.retrieval.app import create_app as retrieval_app
    from services.scheduler.app import create_app as scheduler_app

    apps = {
        "scheduler": scheduler_app(scheduler=real_stages.scheduler._scheduler),
        "retrieval": retrieval_app(matcher=real_stages.retrieval._matcher),
        "blender": blender_app(blender=real_stages.blender._blender),
    }
    if not any(getattr(r, "path", "") == "/v1/blend/stream" for r in apps["blender"].routes):  # older blender app
        from services.blender.stream_ws import install_blend_stream

        install_blend_stream(apps["blender"])
    with ExitStack() as stack:
        urls = {name: stack.enter_context(serve(app)) for name, app in apps.items()}
        settings = GatewaySettings(
            gateway_mode="distributed",
            scheduler_url=urls["scheduler"],
            retrieval_url=urls["retrieval"],
            blender_url=urls["blender"],
        )
        stages = http_stages(settings, motion_db)
        stack.callback(stages.close)
        yield build_pipeline(settings, stages, motion_db)


def test_distributed_gives_the_same_output_as_embedded(real_pipeline, real_stages, motion_db) -> None:
    embedded = messages(real_pipeline)
    with distributed(real_stages, motion_db) as pipeline:
        remote = messages(pipeline)
        with TestClient(create_app(pipeline.settings, pipeline=pipeline)) as client:
            assert client.get("/readyz").status_code == 200
            r = client.post("/v1/generate", json={"story": "He walks to the moon.", "scene_name": "park"})
            assert r.status_code == 422 and r.json()["error"]["field"] == "story"
            r = client.post("/v1/generate", json={"story": SHORT, "scene_name": "park", "blend_method": "teleport"})
            assert r.status_code == 422 and r.json()["error"]["field"] == "blend_method"
    # Picks may be reported earlier over HTTP (segments run ahead of the blender's output);
    # the content of each kind is the same.
    for kind in ("plan", "pick", "frames", "done"):
        assert [m for m in remote if m["type"] == kind] == [m for m in embedded if m["type"] == kind], kind


def test_distributed_client_disconnect_stops_the_stages(real_stages, motion_db) -> None:
    with distributed(real_stages, motion_db) as pipeline:
        with TestClient(create_app(pipeline.settings, pipeline=pipeline)) as client:
            with client.websocket_connect("/v1/stream") as ws:
                ws.send_text(
                    json.dumps(
                        {"story": " ".join([STORY] * 8), "scene_name": "park", "blend_method": "inertialization"}
                    )
                )
                while json.loads(ws.receive_text())["type"] != "frames":
                    pass
            deadline = time.monotonic() + 10
            while pipeline.counters.active and time.monotonic() < deadline:
                time.sleep(0.05)
        assert pipeline.counters.active == 0 and pipeline.counters.cancelled == 1
        assert pipeline.counters.frames_out < 8 * 1800


def test_concurrent_generations_give_the_same_output_as_one_alone(real_pipeline) -> None:
    from concurrent.futures import ThreadPoolExecutor

    alone = messages(real_pipeline)
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda _: messages(real_pipeline), range(4)))
    for out in together:
        assert out == alone
    assert real_pipeline.counters.active == 0
