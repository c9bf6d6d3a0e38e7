"""WS /v1/blend/stream: clip references in as retrieval makes them, blended frames out at once.

Added by the gateway for the distributed pipeline: a POST cannot stream both ways,
so the gateway streams segments over a WebSocket. The messages are declared in proto.v1.blend
(BlendStreamStart, BlendStreamSegment, BlendStreamEnd in; frame chunks, BlendStreamDone or
BlendStreamError out). A client that goes away ends the segment stream, so the blender stops
at once. The handshake's deadline header (proto.v1.deadline) bounds the work up to the first
frames (503 deadline_exceeded past it, in band). Every error is a BlendStreamError carrying what
POST /v1/blend answers for the same failure (proto.v1.errors.stage_error: the one mapping).
`install_blend_stream(app)` adds the route to the blender's FastAPI app.
"""

from __future__ import annotations

import queue
from collections.abc import Iterator

import anyio
from fastapi import FastAPI, WebSocket, WebSocketDisconnect

from motioncore import budget
from proto.v1.blend import (
    BlendSegment,
    BlendStreamDone,
    BlendStreamEnd,
    BlendStreamError,
    BlendStreamMessageError,
    parse_blend_stream_message,
    parse_blend_stream_start,
)
from proto.v1.errors import NotReady, StageError, stage_error
from proto.v1.frames import FrameChunk, encode_frame_chunk
from runtime.stage_deadline import request_deadline

_END = object()


def _error(exc: BaseException) -> str:
    """The in-band message for any exception the blend raised (a bug is logged, its text not sent)."""
    err = stage_error(exc, "blender")
    return BlendStreamError(status=err.status, error=err.body()).model_dump_json()


async def _receive_text(websocket: WebSocket) -> str:
    """The next text message; a binary one is malformed (only frames travel as binary, outward)."""
    message = await websocket.receive()
    if message["type"] == "websocket.disconnect":
        raise WebSocketDisconnect(message.get("code", 1000), message.get("reason"))
    text = message.get("text")
    if text is None:
        raise BlendStreamMessageError("a binary message where a JSON text message was expected", None)
    return str(text)


def install_blend_stream(app: FastAPI) -> None:
    @app.websocket("/v1/blend/stream")
    async def blend_stream(websocket: WebSocket) -> None:
        await websocket.accept()
        try:  # the gateway's deadline (proto.v1.deadline): the work before the first frames
            end = request_deadline(websocket)
        except StageError as exc:
            await websocket.send_text(_error(exc))
            await websocket.close()
            return
        blender = getattr(websocket.app.state, "blender", None)
        if blender is None:
            await websocket.send_text(_error(NotReady("the blender is still loading")))
            await websocket.close()
            return
        try:
            start = parse_blend_stream_start(await _receive_text(websocket))
        except WebSocketDisconnect:
            return
        except BlendStreamMessageError as exc:
            await websocket.send_text(_error(StageError(f"first message: {exc}", exc.field)))
            await websocket.close()
            return

        # Parsed segments, a BlendStreamMessageError (reported in band, in order, by the blend
        # that reaches it), or _END.
        inbox: queue.Queue = queue.Queue()

        def segments() -> Iterator[BlendSegment]:
            while True:
                item = inbox.get()
                if item is _END:
                    return
                if isinstance(item, BlendStreamMessageError):
                    raise _BadSegment(str(item), item.field)
                yield item

        try:
            with budget.until(end):
                budget.check("blending")
                frames = blender.blend_stream(segments(), start.method, start.transition_frames)
        except Exception as exc:  # noqa: BLE001 - reported in band, as POST /v1/blend answers it
            await websocket.send_text(_error(exc))
            await websocket.close()
            return

        async def receive() -> None:
            nsegments = 0
            try:
                while True:
                    try:
                        message = parse_blend_stream_message(await _receive_text(websocket), nsegments)
                    except BlendStreamMessageError as exc:
                        inbox.put(exc)  # the blend stops there and says which field
                        return
                    if isinstance(message, BlendStreamEnd):
                        inbox.put(_END)
                        return
                    inbox.put(message.segment)
                    nsegments += 1
            except (WebSocketDisconnect, RuntimeError):
                inbox.put(_END)  # the client left: no more segments

        async with anyio.create_task_group() as tg:
            tg.start_soon(receive)
            try:
                first: float | None = end  # only the first frames are under the deadline, as embedded
                while True:
                    try:
                        chunk = await anyio.to_thread.run_sync(_next_within, frames, first)
                    except Exception as exc:  # noqa: BLE001 - the blend's own failure, in band (stage_error logs a bug)
                        await _report(websocket, exc)
                        return
                    first = None
                    if chunk is None:
                        break
                    await websocket.send_bytes(encode_frame_chunk(chunk))
                await websocket.send_text(BlendStreamDone().model_dump_json())
                await websocket.close()
            except (WebSocketDisconnect, RuntimeError, OSError):
                pass  # the client is gone
            finally:
                inbox.put(_END)
                with anyio.CancelScope(shield=True):
                    await anyio.to_thread.run_sync(frames.close)
                tg.cancel_scope.cancel()


async def _report(websocket: WebSocket, exc: BaseException) -> None:
    """Send the error in band and close, unless the client has gone meanwhile."""
    try:
        await websocket.send_text(_error(exc))
        await websocket.close()
    except (WebSocketDisconnect, RuntimeError, OSError):
        pass


def _next_within(frames: Iterator[FrameChunk], end: float | None) -> FrameChunk | None:
    """The next chunk (None at the end), made within the deadline `end` (None: none)."""
    with budget.until(end):
        return next(frames, None)


class _BadSegment(StageError, ValueError):
    """A segment message that did not parse, raised where the blend reaches it (422)."""
