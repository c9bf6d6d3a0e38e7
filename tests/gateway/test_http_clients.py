"""HTTP stage clients: timeouts, retries only where safe, 503 + Retry-After naming the stage."""

from __future__ import annotations

import json
import socket

import httpx
import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.errors import GatewayError, StageFailed, StageUnavailable
from gateway.pipeline.http import HttpBlender, HttpRetrieval, HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db
from tests.gateway.servers import serve

FAST = GatewaySettings(connect_timeout_s=0.5, read_timeout_s=1.0, retries=2, retry_backoff_s=0.01, retry_after_s=7)


def closed_port_url() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"http://127.0.0.1:{port}"  # nothing listens there now


def plan():
    return FakeScheduler().plan("Walk. Walk.", SCENE)


def test_plan_is_retried_on_connection_failure_then_succeeds() -> None:
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(request.url.path)
        if len(calls) < 3:
            raise httpx.ConnectError("refused", request=request)
        return httpx.Response(200, json=plan().model_dump(mode="json"))

    client = HttpScheduler("http://scheduler", FAST, transport=httpx.MockTransport(handler))
    assert len(client.plan("Walk. Walk.", SCENE, "rules", None).segments) == 2
    assert calls == ["/v1/plan"] * 3


def test_plan_gives_up_with_503_naming_the_stage() -> None:
    client = HttpScheduler(closed_port_url(), FAST)
    with pytest.raises(StageUnavailable) as info:
        client.plan("Walk.", SCENE, "rules", None)
    assert info.value.stage == "scheduler" and "scheduler" in info.value.message and info.value.retry_after_s == 7


SECRET_TEXT = "upstream said sk-live-1234 at 10.9.8.7"


@pytest.mark.parametrize("raised, says", [
    (httpx.ConnectError, "connection failed"),
    (httpx.ConnectTimeout, "connect timeout of 0.5 s"),
    (httpx.ReadTimeout, "read timeout of 1 s"),
    (httpx.RemoteProtocolError, "closed the connection"),
])
def test_an_unreachable_stage_is_a_503_saying_what_to_check_not_the_errors_text(
        raised: type[httpx.TransportError], says: str, caplog: pytest.LogCaptureFixture) -> None:
    """Errors never carry another system's text or an exception's: the network
    error's text is logged, the client reads what failed and what to check."""

    def handler(request: httpx.Request) -> httpx.Response:
        raise raised(SECRET_TEXT, request=request)

    client = HttpScheduler("http://scheduler.internal:8001", FAST, transport=httpx.MockTransport(handler))
    with caplog.at_level("WARNING", logger="storymotion"), pytest.raises(StageUnavailable) as info:
        client.plan("Walk.", SCENE, "rules", None)
    message = info.value.message
    assert says in message and "scheduler" in message, message
    assert "sk-live" not in message and "10.9.8.7" not in message and raised.__name__ not in message, message
    if raised is not httpx.ReadTimeout:
        assert "STORYMOTION_SCHEDULER_URL" in message, message
    assert any(SECRET_TEXT in r.getMessage() and "scheduler.internal" in r.getMessage() for r in caplog.records)


def test_stage_4xx_keeps_status_type_and_field_and_is_not_retried() -> None:
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(1)
        return httpx.Response(
            422, json={"error": {"type": "unknown_location", "message": "Unknown location 'moon'.", "field": "story"}}
        )

    client = HttpScheduler("http://scheduler", FAST, transport=httpx.MockTransport(handler))
    with pytest.raises(GatewayError) as info:
        client.plan("Walk to the moon.", SCENE, "rules", None)
    assert (info.value.status, info.value.type, info.value.field) == (422, "unknown_location", "story")
    assert len(calls) == 1


def test_a_pick_stream_that_breaks_is_not_replayed() -> None:
    calls = []
    pick = next(iter(FakeMatcher().match_plan(plan()))).model_dump(mode="json")

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(1)

        def body():
            yield (json.dumps(pick) + "\n").encode()
            raise httpx.ReadError("connection reset")

        return httpx.Response(200, content=body(), headers={"content-type": "application/x-ndjson"})

    client = HttpRetrieval("http://retrieval", FAST, transport=httpx.MockTransport(handler))
    stream = client.match(plan(), 0)
    items = iter(stream)
    assert next(items).segment_index == 0
    with pytest.raises(StageFailed):
        next(items)
    assert len(calls) == 1


def test_in_band_retrieval_error_names_the_field() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        line = json.dumps({"error": {"type": "plan_error", "message": "bad text", "field": "plan.segments[1].text"}})
        return httpx.Response(200, content=(line + "\n").encode())

    client = HttpRetrieval("http://retrieval", FAST, transport=httpx.MockTransport(handler))
    with pytest.raises(GatewayError) as info:
        client.match(plan(), 0)
    assert info.value.field == "plan.segments[1].text"


def test_blender_down_is_503_before_any_output() -> None:
    with pytest.raises(StageUnavailable) as info:
        HttpBlender(closed_port_url(), FAST).blend(iter([]), "pmt", 10)
    assert info.value.stage == "blender"


def _blender_saying(*replies: str):
    """A blender stream endpoint that reads the first message, answers `replies` and closes."""
    from proto.v1.blend import parse_blend_stream_start

    app, starts = FastAPI(), []
    app.get("/healthz")(lambda: {"ok": True})

    @app.websocket("/v1/blend/stream")
    async def stream(ws: WebSocket) -> None:
        await ws.accept()
        starts.append(parse_blend_stream_start(await ws.receive_text()))
        for reply in replies:
            await ws.send_text(reply)
        await ws.close()

    return app, starts


def test_blender_stream_error_keeps_its_type_and_field() -> None:
    from proto.v1.blend import BlendStreamError
    from proto.v1.common import ErrorBody

    error = ErrorBody(type="validation_error", message="method: no checkpoint", field="method")
    app, starts = _blender_saying(BlendStreamError(error=error).model_dump_json())
    with serve(app) as url, pytest.raises(GatewayError) as info:
        list(HttpBlender(url, FAST).blend(iter([]), "inertialization", 12))
    assert (starts[0].method, starts[0].transition_frames) == ("inertialization", 12)
    assert (info.value.status, info.value.type, info.value.field) == (422, "validation_error", "blend_method")


def test_blender_stream_message_outside_the_protocol_is_a_stage_failure() -> None:
    app, _ = _blender_saying('{"type": "finished"}')
    with serve(app) as url, pytest.raises(StageFailed, match="outside the protocol: type"):
        list(HttpBlender(url, FAST).blend(iter([]), "pmt", 10))


def test_blend_method_outside_the_protocol_is_refused_before_connecting() -> None:
    with pytest.raises(GatewayError) as info:  # not StageUnavailable: nothing listens there
        HttpBlender(closed_port_url(), FAST).blend(iter([]), "blend_harder", 10)
    assert (info.value.status, info.value.field) == (422, "blend_method")


@pytest.mark.parametrize("down", ["scheduler", "retrieval", "blender"])
def test_generate_answers_503_with_retry_after_when_a_stage_is_down(down: str) -> None:
    url = closed_port_url()
    stages = Stages(
        HttpScheduler(url, FAST) if down == "scheduler" else InProcessScheduler(FakeScheduler()),
        HttpRetrieval(url, FAST) if down == "retrieval" else InProcessRetrieval(FakeMatcher()),
        HttpBlender(url, FAST) if down == "blender" else InProcessBlender(FakeBlender()),
    )
    pipeline = Pipeline(stages, fake_db(), FAST, SceneStore({"yard": SCENE}))
    with TestClient(create_app(FAST, pipeline=pipeline)) as client:
        r = client.post("/v1/generate", json={"story": "Walk. Walk.", "scene_name": "yard"})
        assert r.status_code == 503
        assert r.headers["retry-after"] == "7"
        error = r.json()["error"]
        assert error["type"] == "stage_unavailable" and down in error["message"]
        ready = client.get("/readyz")
        assert ready.status_code == 503 and down in ready.json()["error"]["message"]
    assert pipeline.counters.active == 0
