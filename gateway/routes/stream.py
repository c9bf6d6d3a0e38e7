"""WS /v1/stream: one GenerateRequest in, the stream messages out (frames in chunks), then close.

The request is held to the limits of an HTTP body (gateway.security.limits): at most
max_request_bytes, a text message, within first_message_timeout_s; otherwise one error
message (the envelope) and a close.

A client that closes the socket stops the generation: a watcher task waits for the
disconnect and cancels the sending loop, whose cleanup closes the generation.
"""

from __future__ import annotations

from collections.abc import Callable

import anyio
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from gateway.encoders.cast import cast_message_texts
from gateway.encoders.messages import dumps, message_texts
from gateway.errors import GatewayError, error_body
from gateway.routes.deps import WsPipelineDep
from gateway.routes.streaming import drive
from gateway.security.budget import key_of, start_within_budget
from proto.v1.gateway import ErrorMessage, GenerateRequest
from runtime.server_limits import ServerLimits

router = APIRouter(prefix="/v1", tags=["generate"])


async def _send_error(websocket: WebSocket, exc: BaseException) -> None:
    _, body, _ = error_body(exc)
    await websocket.send_text(dumps(ErrorMessage(error=body).model_dump(mode="json")))
    await websocket.close(code=1000)


async def _first_message(websocket: WebSocket) -> str:
    """The request: one text message of at most max_request_bytes (as an HTTP body), within
    first_message_timeout_s of the accept (a socket that never speaks holds a stream slot of
    its key); GatewayError otherwise, and WebSocketDisconnect when the client left."""
    limits = getattr(websocket.app.state, "limits", None)
    limit = getattr(limits, "max_request_bytes", ServerLimits.max_request_bytes)
    timeout = getattr(limits, "first_message_timeout_s", 10.0)
    with anyio.move_on_after(timeout):
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            raise WebSocketDisconnect(message.get("code", 1000))
        text = message.get("text")
        if text is None:
            raise GatewayError("send the request as one text message (JSON), not a binary one", status=400,
                               type="bad_request")
        if len(text) > limit and len(text.encode()) > limit:
            raise GatewayError(f"the request message is larger than {limit} bytes", status=413,
                               type="request_too_large")
        return str(text)
    raise GatewayError(f"no request within {timeout:g} s of opening the socket", status=408, type="request_timeout")


@router.websocket("/stream")
async def stream(websocket: WebSocket, pipeline: WsPipelineDep) -> None:
    await websocket.accept()
    try:
        raw = await _first_message(websocket)
    except WebSocketDisconnect:
        return
    except GatewayError as exc:
        await _send_error(websocket, exc)
        return
    try:
        request = GenerateRequest.model_validate_json(raw)
        generation, lease = await run_in_threadpool(
            start_within_budget, pipeline, request, getattr(websocket.app.state, "output_budget", None),
            key_of(websocket), True)  # a stream whatever its `format`: paced per key, no output total
    except (ValidationError, Exception) as exc:  # noqa: BLE001 - every failure is reported the same way
        await _send_error(websocket, exc)
        return

    try:
        async with anyio.create_task_group() as tg:

            async def watch_disconnect() -> None:
                while True:
                    message = await websocket.receive()
                    if message["type"] == "websocket.disconnect":
                        generation.cancelled.set()
                        tg.cancel_scope.cancel()
                        return

            tg.start_soon(watch_disconnect)
            try:
                rate = getattr(websocket.app.state, "stream_rate", None)
                pace = rate.pacer(key_of(websocket)) if rate is not None else None
                texts: Callable = cast_message_texts if getattr(generation, "cast_story", False) else message_texts
                async for _, text in drive(generation, texts, pace):
                    await websocket.send_text(text)
                await websocket.close(code=1000)
            except (WebSocketDisconnect, RuntimeError, OSError):
                generation.cancelled.set()
            tg.cancel_scope.cancel()
    finally:
        if lease is not None:
            lease.release()
        # drive() closes the generation; this covers a cancel that came before it started.
        with anyio.CancelScope(shield=True):
            await anyio.to_thread.run_sync(generation.close)
