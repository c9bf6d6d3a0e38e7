"""The HTTP server the gateway and the stage services run: uvicorn with deadlines on slow clients.

uvicorn (h11) starts its keep-alive timer only after a first response, and never times a
request's headers or body: ten clients that send half a request line hold ten connections for
ever. `server_config` gives uvicorn a protocol that closes a connection whose headers are not
complete `header_timeout_s` after it opened (or after its previous response), answers 408 (the
error envelope) and closes when a body is not complete `body_timeout_s` after its headers, and
bounds the connections served at once (`limit_concurrency`: 503 beyond). WebSockets, once
upgraded, are their protocol's (ping/pong) and are not timed here; a WebSocket message is held
to `max_request_bytes` like a body (uvicorn's default is 16 MiB; the socket closes with 1009).
`BodyLimit` answers 413 (the error envelope) for a larger HTTP body (the stages use it; the
gateway's security layer has its own).

SIGTERM: uvicorn waits for every open request before it exits, and a request whose worker
thread is busy (a loop on hostile input) is never done: the process did not stop.
`run` gives open requests `shutdown_grace_s / 2` to finish (then uvicorn cancels them), and a
watchdog ends the process at `shutdown_grace_s - 1` s after the signal, whatever is still
running, so it always stops within the grace period its supervisor allows (Docker: 10 s).
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import threading
from typing import TYPE_CHECKING, Any

import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol, RequestResponseCycle

if TYPE_CHECKING:
    from starlette.types import ASGIApp, Message, Receive, Scope, Send

from proto.v1.errors import error_envelope
from runtime.server_limits import ServerLimits

log = logging.getLogger("storymotion.server")


_TIMEOUT_BODY = json.dumps(error_envelope("request_timeout", "the request body did not arrive in time"),
                           separators=(",", ":")).encode()
_TIMEOUT_RESPONSE = (b"HTTP/1.1 408 Request Timeout\r\ncontent-type: application/json\r\nconnection: close\r\n"
                     b"content-length: " + str(len(_TIMEOUT_BODY)).encode() + b"\r\n\r\n" + _TIMEOUT_BODY)


class DeadlineH11Protocol(H11Protocol):
    """H11Protocol with a header deadline per request and a body deadline per request."""

    header_timeout_s = ServerLimits.header_timeout_s
    body_timeout_s = ServerLimits.body_timeout_s

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        self._header_timer: asyncio.TimerHandle | None = None
        self._body_timer: asyncio.TimerHandle | None = None
        super().connection_made(transport)
        self._arm_header()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_timers()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        before = self.cycle
        super().data_received(data)
        if self.transport.get_protocol() is not self:  # upgraded to a WebSocket: not ours to time
            self._cancel_timers()
            return
        cycle = self.cycle
        if cycle is not None and cycle is not before:  # a request's headers are complete
            self._cancel(self._header_timer)
            self._header_timer = None
            if cycle.more_body and not self.transport.is_closing():
                self._cancel(self._body_timer)
                self._body_timer = self.loop.call_later(self.body_timeout_s, self._on_body_timeout, cycle)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._cancel(self._body_timer)
        self._body_timer = None
        if not self.transport.is_closing():
            self._arm_header()  # the next request's headers, if any, are timed too

    # ------------------------------------------------------------------------------ timers

    @staticmethod
    def _cancel(timer: asyncio.TimerHandle | None) -> None:
        if timer is not None:
            timer.cancel()

    def _cancel_timers(self) -> None:
        self._cancel(self._header_timer)
        self._cancel(self._body_timer)
        self._header_timer = self._body_timer = None

    def _arm_header(self) -> None:
        self._cancel(self._header_timer)
        self._header_timer = self.loop.call_later(self.header_timeout_s, self._on_header_timeout)

    def _on_header_timeout(self) -> None:
        self._header_timer = None
        if self.transport.is_closing():
            return
        if self.cycle is not None and not self.cycle.response_complete:
            return  # a (pipelined) request is being answered
        self.transport.close()

    def _on_body_timeout(self, cycle: RequestResponseCycle) -> None:
        self._body_timer = None
        if cycle is not self.cycle or not cycle.more_body or self.transport.is_closing():
            return
        if not cycle.response_started:
            self.transport.write(_TIMEOUT_RESPONSE)
        self.transport.close()


def protocol_class(limits: ServerLimits) -> type[DeadlineH11Protocol]:
    return type("DeadlineH11Protocol", (DeadlineH11Protocol,),
                {"header_timeout_s": limits.header_timeout_s, "body_timeout_s": limits.body_timeout_s})


def server_config(app: ASGIApp, host: str, port: int, limits: ServerLimits,
                  **kwargs: Any) -> uvicorn.Config:  # noqa: ANN401 - uvicorn.Config's own keywords, passed on
    # uvicorn types timeout_keep_alive and timeout_graceful_shutdown as int but only hands them
    # to loop.call_later / asyncio.timeout (seconds, a float)
    return uvicorn.Config(app, host=host, port=port, http=protocol_class(limits),  # type: ignore[arg-type]
                          limit_concurrency=limits.max_connections,
                          timeout_keep_alive=limits.keep_alive_s,  # type: ignore[arg-type]
                          timeout_graceful_shutdown=limits.shutdown_grace_s / 2,  # type: ignore[arg-type]
                          ws_max_size=limits.max_request_bytes,
                          **kwargs)


class GracefulServer(uvicorn.Server):
    """uvicorn's server, with a watchdog that ends the process `grace_s - 1` s after the first
    exit signal if the orderly shutdown has not finished by then (a worker thread that never
    returns keeps uvicorn, and the interpreter's exit, waiting for ever)."""

    def __init__(self, config: uvicorn.Config, grace_s: float) -> None:
        super().__init__(config)
        self.grace_s = grace_s
        self._watchdog: threading.Timer | None = None

    def handle_exit(self, sig: int, frame: Any) -> None:  # noqa: ANN401 - a frame object
        if self._watchdog is None:
            self._watchdog = threading.Timer(max(0.5, self.grace_s - 1.0), _force_exit, args=(self.grace_s,))
            self._watchdog.daemon = True
            self._watchdog.start()
        super().handle_exit(sig, frame)


def _force_exit(grace_s: float) -> None:
    log.error("still busy %g s after the exit signal: stopping now, whatever is running", grace_s - 1.0)
    for handler in logging.getLogger().handlers:
        handler.flush()
    os._exit(1)


# glibc malloc: M_MMAP_THRESHOLD (-3) and M_ARENA_MAX (-8), mallopt(3)
_M_MMAP_THRESHOLD, _M_ARENA_MAX = -3, -8


def tune_malloc() -> bool:
    """Let the process give back the memory of large requests (glibc only; True if applied).

    glibc raises its mmap threshold after each large free, so later megabyte buffers (request
    bodies, a rig's text, its parse) come from heaps it never returns, one heap per thread:
    50 refused 1 MiB requests left the gateway 25-30 % larger for good (bench hostile). A fixed
    128 KiB threshold (buffers above it are mapped and unmapped) and two arenas keep it within
    1-2 %. The MALLOC_MMAP_THRESHOLD_ / MALLOC_ARENA_MAX environment variables win if set."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl, macOS)
        return False
    if "MALLOC_MMAP_THRESHOLD_" not in os.environ:
        mallopt(_M_MMAP_THRESHOLD, 128 * 1024)
    if "MALLOC_ARENA_MAX" not in os.environ:
        mallopt(_M_ARENA_MAX, 2)
    return True


def run(app: ASGIApp, host: str, port: int, limits: ServerLimits | None = None,
        **kwargs: Any) -> None:  # noqa: ANN401 - uvicorn.Config's own keywords, passed on
    """Serve `app` until interrupted (blocking), with `limits` (defaults: ServerLimits())."""
    limits = limits or ServerLimits()
    tune_malloc()
    GracefulServer(server_config(app, host, port, limits, **kwargs), limits.shutdown_grace_s).run()


class BodyLimit:
    """Pure ASGI: an HTTP body over `limit` bytes is a 413 (the error envelope), by its
    Content-Length or counted as it arrives (the stage services' body limit)."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    too_big = int(value) > self.limit
                except ValueError:
                    too_big = True
                if too_big:
                    await self._refuse(send)
                    return
        # read the body up to the limit first (the stages read whole bodies anyway), then
        # replay it: a 413 raised from inside the app would be its 500
        chunks: list[bytes] = []
        seen = 0
        gone: Message | None = None
        while True:
            message = await receive()
            if message["type"] != "http.request":
                gone = message  # a disconnect: the app sees it first
                break
            seen += len(message.get("body", b""))
            if seen > self.limit:
                await self._refuse(send)
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if gone is not None:
                return gone
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, send: Send) -> None:
        body = json.dumps(error_envelope("request_too_large", f"the request body is larger than {self.limit} bytes"),
                          separators=(",", ":")).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})

