"""A client that goes away mid-stream stops the generation (real HTTP server, real socket)."""

from __future__ import annotations

import gc
import json
import time
import weakref

import httpx
import pytest

from gateway.app import create_app
from gateway.settings import GatewaySettings
from tests.gateway.fakes import FakeBlender, FakeMatcher, fake_pipeline
from tests.gateway.servers import serve


@pytest.mark.parametrize("fmt", ["ndjson", "sse", "bvh", "binary"])
def test_disconnecting_client_stops_generation_and_leaves_nothing(fmt: str) -> None:
    # BVH states its frame count first, so every pick is made before the response (quickly,
    # here): then only the blending is left to stop.
    prematched = fmt == "bvh"
    matcher, blender = FakeMatcher(delay_s=0.0 if prematched else 0.005, repeat=30), FakeBlender()
    pipeline = fake_pipeline(matcher=matcher, blender=blender)
    generations: list[weakref.ref] = []
    start = pipeline.start

    def tracked_start(request, plan=None):
        generation = start(request, plan=plan)
        generations.append(weakref.ref(generation))
        return generation

    pipeline.start = tracked_start  # type: ignore[method-assign]
    story = ". ".join(["Walk"] * 300)  # 600 s of motion, 9000 picks at 5 ms each: 45 s if not stopped
    with serve(create_app(GatewaySettings(), pipeline=pipeline)) as url:
        with httpx.Client(base_url=url, timeout=10) as client:
            with client.stream("POST", "/v1/generate", json={"story": story, "scene_name": "yard", "format": fmt}) as r:
                assert r.status_code == 200
                got = 0
                for chunk in r.iter_bytes():
                    got += len(chunk)
                    if got > 20_000:
                        break
            # the response is closed here: the server sees the socket go away
        assert matcher.closed.wait(5), "retrieval kept matching after the client left"
        assert blender.closed.wait(5), "the blender kept blending after the client left"
        deadline = time.monotonic() + 5
        while pipeline.counters.active and time.monotonic() < deadline:
            time.sleep(0.05)
        made = matcher.made
        time.sleep(0.2)
        assert matcher.made == made, "picks are still being made"
    assert pipeline.counters.active == 0 and pipeline.counters.cancelled == 1
    if prematched:
        assert blender.frames < 18000 / 2, "the blender kept blending after the client left"
    else:
        assert made < 9000 / 2
    gc.collect()
    assert len(generations) == 1 and generations[0]() is None, "the generation is still referenced"


def test_server_streams_the_first_frames_quickly_for_a_long_story() -> None:
    pipeline = fake_pipeline(matcher=FakeMatcher(delay_s=0.004))
    story = ". ".join(["Walk"] * 250)  # 500 s (the gateway caps a stream at 600 s)
    with serve(create_app(GatewaySettings(), pipeline=pipeline)) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            t0 = time.perf_counter()
            with client.stream("POST", "/v1/generate", json={"story": story, "scene_name": "yard"}) as r:
                for line in r.iter_lines():
                    if json.loads(line)["type"] == "frames":
                        first = time.perf_counter() - t0
                        break
    assert first < 1.0  # 250 picks at 4 ms would be 1 s alone: frames come before matching ends
