"""WS /v1/blend/stream: clip references in as retrieval makes them, blended frames out at once.

Added by the gateway (issue 6) for the distributed pipeline: a POST cannot stream both ways
(the HTTP client sends the whole body before it reads), so the gateway streams segments over
a WebSocket. Protocol:
    client -> {"method": "pmt", "transition_frames": 10}                 (text, first)
    client -> {"type": "segment", "segment": BlendSegment}               (text, one per clip)
    client -> {"type": "end"}                                            (text, last)
    server -> proto.v1.frames chunk (binary), as soon as Blender.blend_stream yields it
    server -> {"type": "done"} then close, or {"type": "error", "error": {type, message, field}}
A client that goes away ends the segment stream, so the blender stops at once.
`install_blend_stream(app)` adds the route to the blender's FastAPI app.
"""

from __future__ import annotations

import json
import queue
from collections.abc import Iterator

import anyio
from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from proto.v1.blend import BlendSegment
from proto.v1.frames import encode_frame_chunk

_END = object()


def _error(kind: str, message: str, field: str | None) -> str:
    return json.dumps({"type": "error", "error": {"type": kind, "message": message, "field": field}})


def install_blend_stream(app: FastAPI) -> None:
    @app.websocket("/v1/blend/stream")
    async def blend_stream(websocket: WebSocket) -> None:
        await websocket.accept()
        blender = getattr(websocket.app.state, "blender", None)
        if blender is None:
            await websocket.send_text(_error("loading", "the blender is still loading", None))
            await websocket.close()
            return
        try:
            options = json.loads(await websocket.receive_text())
            method = options.get("method", "pmt")
            transition_frames = options.get("transition_frames", 10)
        except WebSocketDisconnect:
            return
        except (ValueError, AttributeError):
            await websocket.send_text(_error("validation_error", "first message must be a JSON object", "options"))
            await websocket.close()
            return

        inbox: queue.Queue = queue.Queue()

        def segments() -> Iterator[BlendSegment]:
            index = 0
            while True:
                item = inbox.get()
                if item is _END:
                    return
                try:
                    yield BlendSegment.model_validate(item)
                except ValidationError as exc:
                    first = exc.errors()[0]
                    field = ".".join(str(p) for p in ("segments", index, *first.get("loc", ())))
                    raise _BadSegment(f"{field}: {first.get('msg')}", field) from None
                index += 1

        try:
            frames = blender.blend_stream(segments(), method, transition_frames)
        except Exception as exc:  # noqa: BLE001 - BlendError and kin name their field
            await websocket.send_text(
                _error(getattr(exc, "kind", "validation_error"), str(exc), getattr(exc, "field", None))
            )
            await websocket.close()
            return

        async def receive() -> None:
            try:
                while True:
                    message = json.loads(await websocket.receive_text())
                    if message.get("type") == "segment":
                        inbox.put(message.get("segment"))
                    elif message.get("type") == "end":
                        inbox.put(_END)
                        return
            except (WebSocketDisconnect, ValueError, RuntimeError):
                inbox.put(_END)  # the client left (or spoke nonsense): no more segments

        async with anyio.create_task_group() as tg:
            tg.start_soon(receive)
            try:
                while True:
                    chunk = await anyio.to_thread.run_sync(next, frames, None)
                    if chunk is None:
                        break
                    await websocket.send_bytes(encode_frame_chunk(chunk))
                await websocket.send_text(json.dumps({"type": "done"}))
                await websocket.close()
            except (WebSocketDisconnect, RuntimeError, OSError):
                pass  # the client is gone
            except Exception as exc:  # noqa: BLE001 - reported in band
                try:
                    await websocket.send_text(
                        _error(getattr(exc, "kind", "blend_error"), str(exc), getattr(exc, "field", None))
                    )
                    await websocket.close()
                except (WebSocketDisconnect, RuntimeError, OSError):
                    pass
            finally:
                inbox.put(_END)
                with anyio.CancelScope(shield=True):
                    await anyio.to_thread.run_sync(frames.close)
                tg.cancel_scope.cancel()


class _BadSegment(ValueError):
    def __init__(self, message: str, field: str):
        super().__init__(message)
        self.field = field
        self.kind = "validation_error"
