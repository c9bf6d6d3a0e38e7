"""Streams and bodies have the limits that fit them: a stream (NDJSON, SSE, binary,
the WebSocket) is for motion of any length, so it has no per-request total and its key's
frames per second of wall time are paced; a body (JSON, BVH, GLB) keeps its cap, which by
default agrees with the motion-length limit (STORYMOTION_MAX_MOTION_S)."""

from __future__ import annotations

import json
import time

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.security.streamrate import StreamRate
from gateway.settings import GatewaySettings
from gateway.validation import output_limit
from tests.gateway.fakes import fake_pipeline


def _story(n: int) -> str:
    return " ".join(["He walks."] * n)  # the fake scheduler: 2 s of motion per sentence


def _client(**settings: object) -> TestClient:
    s = GatewaySettings(**settings)
    return TestClient(create_app(s, pipeline=fake_pipeline(settings=s)))


@pytest.mark.parametrize("fmt", ["ndjson", "sse", "binary"])
def test_a_stream_has_no_per_request_total(fmt: str) -> None:
    with _client(max_output_joint_frames=1000) as client:  # 1,000 joint-frames: 200 frames of 5 joints
        r = client.post("/v1/generate", json={"story": _story(10), "scene_name": "yard", "format": fmt})
        assert r.status_code == 200, r.text
        assert r.headers["X-StoryMotion-Frames"] == "600"
        r = client.post("/v1/generate", json={"story": _story(10), "scene_name": "yard", "format": "json"})
        assert r.status_code == 413 and r.json()["error"]["type"] == "output_too_large"


def test_the_websocket_has_no_per_request_total() -> None:
    with _client(max_output_joint_frames=1000) as client, client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps({"story": _story(10), "scene_name": "yard", "format": "json"}))
        frames = 0
        while True:
            m = json.loads(ws.receive_text())
            assert m["type"] != "error", m
            frames += len(m.get("frames", []))
            if m["type"] == "done":
                break
        assert frames == 600


def test_the_body_cap_agrees_with_the_motion_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    from gateway.security.limits import Limits
    from gateway.security.settings import SecuritySettings

    pipeline = fake_pipeline()  # 5 joints
    assert output_limit(pipeline) == 600 * 30 * 5
    monkeypatch.setenv("STORYMOTION_MAX_MOTION_S", "3600")
    assert output_limit(pipeline, Limits.from_settings(SecuritySettings())) == 3600 * 30 * 5
    explicit = fake_pipeline(settings=GatewaySettings(max_output_joint_frames=5000))
    assert output_limit(explicit, Limits.from_settings(SecuritySettings())) == 5000
    # a body of the longest motion the limits allow is served; at 60 fps it is refused naming fps
    monkeypatch.setenv("STORYMOTION_MAX_MOTION_S", "60")
    with TestClient(create_app(pipeline=fake_pipeline())) as client:
        body = {"story": _story(30), "scene_name": "yard", "format": "json"}  # 60 s
        assert client.post("/v1/generate", json=body).status_code == 200
        r = client.post("/v1/generate", json={**body, "fps": 60.0})
        assert r.status_code == 413 and r.json()["error"]["field"] == "fps"


def test_a_keys_streams_are_paced_to_its_frames_per_second() -> None:
    rate = 300.0  # frames/s; the bucket holds 2 s (600 frames)
    with _client(stream_frames_per_s_per_key=rate) as client:
        body = {"story": _story(20), "scene_name": "yard"}  # 40 s: 1,200 frames
        started = time.monotonic()
        r = client.post("/v1/generate", json=body)
        took = time.monotonic() - started
        assert r.status_code == 200
        # 600 frames from the full bucket, the other 600 at 300/s: about 2 s (the last chunk's
        # charge is paid after it left, so 1.8 s at least)
        assert took >= 1.7, took
        started = time.monotonic()  # the bucket is empty now: the next stream of this key waits too
        assert client.post("/v1/generate", json={"story": _story(5), "scene_name": "yard"}).status_code == 200
        assert time.monotonic() - started >= 0.8


def test_stream_rate_charges_per_key() -> None:
    rate = StreamRate(100.0, burst_s=1.0)
    assert rate.charge("a", 100) == 0.0
    assert rate.charge("a", 50) == pytest.approx(0.5, abs=0.05)
    assert rate.charge("b", 100) == 0.0  # another key has its own bucket
