"""The gateway's request deadline inside a stage service (the header of proto.v1.deadline).

`request_deadline(connection)` reads the header and gives the absolute end (time.monotonic()
seconds, counted from the request's arrival: `install(app)`) or None; each stage enters it with
motioncore.budget.until around the work the gateway waits on before its first answer, the same
work the embedded shape runs under the deadline. Past it the work's own budget checks raise
BudgetExceeded, and `deadline_answer` is the 503 deadline_exceeded the gateway relays as it is.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from starlette.requests import HTTPConnection  # at run time: FastAPI reads the annotation

from motioncore import budget
from proto.v1.deadline import DEADLINE_HEADER, parse_deadline_ms
from proto.v1.errors import BadRequest, StageError, deadline_error

if TYPE_CHECKING:
    from fastapi import FastAPI
    from starlette.types import ASGIApp, Receive, Scope, Send


_ARRIVED = "storymotion_arrived"  # scope["state"] key: time.monotonic() when the request came in


class ArrivalTime:
    """Pure ASGI: notes when each request arrived, before its body is read, so that reading and
    decoding a large body (a long plan to match) counts against the deadline as the gateway
    counts it. `install` adds it to a stage's app."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            scope.setdefault("state", {})[_ARRIVED] = time.monotonic()
        await self.app(scope, receive, send)


def install(app: FastAPI) -> None:
    app.add_middleware(ArrivalTime)


def request_deadline(connection: HTTPConnection) -> float | None:
    """The request's deadline as a time.monotonic() end (from its arrival), None without the
    header; a malformed header is a 400 naming it (a FastAPI dependency; a WebSocket calls it too)."""
    try:
        seconds = parse_deadline_ms(connection.headers.get(DEADLINE_HEADER))
    except ValueError as exc:
        raise BadRequest(str(exc), DEADLINE_HEADER) from None
    if seconds is None:
        return None
    return float(connection.scope.get("state", {}).get(_ARRIVED, time.monotonic())) + seconds


def deadline_answer(stage: str, exc: budget.BudgetExceeded) -> StageError:
    """What a stage answers for work its request's deadline cut (as the embedded shape words it)."""
    return deadline_error(f"the {stage} stage's work ({exc.what})")

