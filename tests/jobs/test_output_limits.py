"""The size of a result is bounded: frames x joints per request and per API
key, a JSON result held as text rather than Python objects, stored job results capped.

The fake database has 5 joints and the fake scheduler makes 2 s of motion per sentence.
"""

from __future__ import annotations

import asyncio
import json
import tracemalloc

import httpx
import pytest

from gateway.app import create_app
from gateway.encoders import ENCODERS
from gateway.settings import GatewaySettings
from proto.v1.gateway import GenerateRequest
from tests.gateway.fakes import FakeMatcher, fake_pipeline
from tests.jobs.conftest import story, wait_for


def _client(pipeline) -> httpx.AsyncClient:
    app = create_app(pipeline.settings, pipeline=pipeline)
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1", timeout=30)


async def test_one_result_is_bounded_in_frames_times_joints(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("STORYMOTION_REDIS_URL", raising=False)
    pipeline = fake_pipeline(settings=GatewaySettings(max_output_joint_frames=5000))
    async with _client(pipeline) as c:
        for fmt in ("json", "bvh"):  # bodies (a stream has no per-request total: test_stream_limits)
            body = {"story": story(4), "scene_name": "yard", "format": fmt}
            # 8 s at 30 fps: 240 frames x 5 joints = 1,200: served
            assert (await c.post("/v1/generate", json=body)).status_code == 200
            # at 240 fps: 1,920 x 5 = 9,600 > 5,000: refused before anything is made, naming fps
            r = await c.post("/v1/generate", json={**body, "fps": 240.0})
            assert r.status_code == 413, r.text
            err = r.json()["error"]
            assert err["type"] == "output_too_large" and err["field"] == "fps" and "5,000" in err["message"]
            # too long even at 30 fps: the story is named
            r = await c.post("/v1/generate", json={**body, "story": story(40)})
            assert r.status_code == 413 and r.json()["error"]["field"] == "story"


async def test_open_generations_of_one_key_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("STORYMOTION_REDIS_URL", raising=False)
    pipeline = fake_pipeline(matcher=FakeMatcher(delay_s=0.3),
                             settings=GatewaySettings(max_output_joint_frames_per_key=3000))
    async with _client(pipeline) as c:
        # 1,200 joint-frames each: two fit in 3,000 (bodies: streams are paced instead)
        body = {"story": story(4), "scene_name": "yard", "format": "json"}
        rs = await asyncio.gather(*[c.post("/v1/generate", json=body) for _ in range(3)])
        codes = sorted(r.status_code for r in rs)
        assert codes == [200, 200, 429], codes
        refused = next(r for r in rs if r.status_code == 429)
        assert refused.json()["error"]["type"] == "too_much_output" and int(refused.headers["Retry-After"]) >= 1
        # released when the streams end
        assert (await c.post("/v1/generate", json=body)).status_code == 200
        assert pipeline.counters.active == 0


def test_json_result_is_held_as_text_not_python_objects() -> None:
    """The one-object JSON result is held as text: as lists of floats every frame would take ~10x its size."""
    pipeline = fake_pipeline()
    request = GenerateRequest(story=story(60), scene_name="yard", fps=120.0, format="json")  # 14,400 frames
    tracemalloc.start()
    try:
        with pipeline.start(request) as generation:
            base = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            out = b"".join(ENCODERS["json"](generation))
            peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    result = json.loads(out)
    assert len(result["frames"]) == 14_400 and result["frames"][-1]["frame"] == 14_399
    assert peak < 3.5 * len(out), (peak, len(out))


async def test_a_stored_job_result_is_capped(gateway_env, workers) -> None:
    workers.start(1, STORYMOTION_MAX_RESULT_BYTES="20000", STORYMOTION_TEST_PICK_DELAY_S="0")
    from tests.jobs.conftest import make_client

    async with make_client() as c:
        small = await c.post("/v1/jobs", json={"request": {"story": story(1), "scene_name": "yard"}})
        big = await c.post("/v1/jobs", json={"request": {"story": story(20), "scene_name": "yard", "fps": 120.0}})
        assert small.status_code == big.status_code == 202
        ok = await wait_for(c, small.json()["jobs"][0]["id"], {"complete", "failed"})
        assert ok["status"] == "complete", ok
        job = await wait_for(c, big.json()["jobs"][0]["id"], {"complete", "failed"})
        assert job["status"] == "failed" and job["error"]["type"] == "result_too_large", job
        assert "20,000" in job["error"]["message"]
