"""The HTTP server the gateway and the stage services run: uvicorn with deadlines on slow clients.

uvicorn (h11) starts its keep-alive timer only after a first response, and never times a
request's headers or body: ten clients that send half a request line hold ten connections for
ever. `server_config` gives uvicorn a protocol that closes a connection whose headers are not
complete `header_timeout_s` after it opened (or after its previous response), answers 408 (the
error envelope) and closes when a body is not complete `body_timeout_s` after its headers, and
bounds the connections served at once (`limit_concurrency`: 503 beyond). WebSockets, once
upgraded, are their protocol's (ping/pong) and are not timed here.
"""

from __future__ import annotations

import asyncio
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol, RequestResponseCycle

if TYPE_CHECKING:
    from starlette.types import ASGIApp

from proto.v1.errors import error_envelope


@dataclass(frozen=True)
class ServerLimits:
    header_timeout_s: float = 10.0
    body_timeout_s: float = 30.0
    max_connections: int = 256
    keep_alive_s: float = 5.0

    @classmethod
    def from_settings(cls, settings: object) -> ServerLimits:
        """From any settings object with these four fields (GatewaySettings has them)."""
        return cls(**{f: getattr(settings, f, getattr(cls, f)) for f in cls.__dataclass_fields__})


_TIMEOUT_BODY = json.dumps(error_envelope("request_timeout", "the request body did not arrive in time"),
                           separators=(",", ":")).encode()
_TIMEOUT_RESPONSE = (b"HTTP/1.1 408 Request Timeout\r\ncontent-type: application/json\r\nconnection: close\r\n"
                     b"content-length: " + str(len(_TIMEOUT_BODY)).encode() + b"\r\n\r\n" + _TIMEOUT_BODY)


class DeadlineH11Protocol(H11Protocol):
    """H11Protocol with a header deadline per request and a body deadline per request."""

    header_timeout_s = 10.0
    body_timeout_s = 30.0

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
    # uvicorn types timeout_keep_alive as int but only hands it to loop.call_later (seconds, a float)
    return uvicorn.Config(app, host=host, port=port, http=protocol_class(limits),  # type: ignore[arg-type]
                          limit_concurrency=limits.max_connections,
                          timeout_keep_alive=limits.keep_alive_s,  # type: ignore[arg-type]
                          **kwargs)


def run(app: ASGIApp, host: str, port: int, limits: ServerLimits | None = None,
        **kwargs: Any) -> None:  # noqa: ANN401 - uvicorn.Config's own keywords, passed on
    """Serve `app` until interrupted (blocking), with `limits` (defaults: ServerLimits())."""
    uvicorn.Server(server_config(app, host, port, limits or ServerLimits(), **kwargs)).run()
