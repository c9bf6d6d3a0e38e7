"""Distributed streaming on fake stages behind the real retrieval and blender service apps:
frames reach the client while retrieval is still matching, and bad picks end the stream cleanly."""

from __future__ import annotations

import json
import threading
from contextlib import ExitStack, contextmanager

from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.pipeline.http import HttpBlender, HttpRetrieval
from gateway.pipeline.inprocess import InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db
from tests.gateway.servers import serve


@contextmanager
def fake_services(matcher: FakeMatcher, blender: FakeBlender):
    from services.blender.app import create_app as blender_app
    from services.retrieval.app import create_app as retrieval_app

    with ExitStack() as stack:
        r_url = stack.enter_context(serve(retrieval_app(matcher=matcher)))
        b_url = stack.enter_context(serve(blender_app(blender=blender)))
        settings = GatewaySettings(retrieval_url=r_url, blender_url=b_url, read_timeout_s=15)
        stages = Stages(
            InProcessScheduler(FakeScheduler()), HttpRetrieval(r_url, settings), HttpBlender(b_url, settings)
        )
        stack.callback(stages.close)
        yield Pipeline(stages, fake_db(), settings, SceneStore({"yard": SCENE}))


def test_frames_arrive_while_retrieval_is_still_matching() -> None:
    gate = threading.Event()
    matcher, blender = FakeMatcher(gate=gate), FakeBlender()
    with fake_services(matcher, blender) as pipeline, TestClient(create_app(pipeline.settings, pipeline=pipeline)) as c:
        story = "Walk. Walk on. Walk more. Walk again. Stop walking."
        with c.stream("POST", "/v1/generate", json={"story": story, "scene_name": "yard"}) as r:
            lines = r.iter_lines()
            for line in lines:
                if json.loads(line)["type"] == "frames":
                    break
            assert not gate.is_set() and matcher.made < 5, "the first frame waited for the last pick"
            gate.set()
            rest = [json.loads(line) for line in lines if line]
        assert rest[-1]["type"] == "done"
        frames = [f for m in rest if m["type"] == "frames" for f in m["frames"]]
        assert frames[-1]["frame"] == 299
    assert not matcher.gate_timed_out
    assert pipeline.counters.active == 0


def test_client_leaving_a_distributed_stream_stops_both_services() -> None:
    matcher, blender = FakeMatcher(delay_s=0.005, repeat=20), FakeBlender()
    with fake_services(matcher, blender) as pipeline, TestClient(create_app(pipeline.settings, pipeline=pipeline)) as c:
        with c.websocket_connect("/v1/stream") as ws:
            ws.send_text(json.dumps({"story": ". ".join(["Walk"] * 200), "scene_name": "yard"}))
            while json.loads(ws.receive_text())["type"] != "frames":
                pass
        assert blender.closed.wait(10) and matcher.closed.wait(10)
    assert matcher.made < 4000 and pipeline.counters.active == 0
