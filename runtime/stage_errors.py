"""The error handlers of the stage services' FastAPI apps (scheduler, retrieval, blender).

Every 4xx/5xx answer of a stage is `StageError.envelope()` (proto.v1.errors): the domain's own
StageErrors keep their status, type and field; a request pydantic rejects is a 422 naming the
field in the one path format; an unknown route or method keeps its status; anything else is a
logged 500; work cut by the request's deadline is a 503 deadline_exceeded. The gateway has its
own mapper (gateway/errors.py) over the same StageError.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from motioncore.budget import BudgetExceeded
from proto.v1.errors import StageError, unexpected_error, validation_error
from runtime.stage_deadline import deadline_answer

log = logging.getLogger("storymotion.services")

ValidationMapper = Callable[[Sequence[Mapping[str, Any]]], StageError]


def error_response(exc: StageError, headers: Mapping[str, str] | None = None) -> JSONResponse:
    return JSONResponse(exc.envelope(), status_code=exc.status, headers={**exc.headers(), **(headers or {})})


def install_error_handlers(app: FastAPI, validation: ValidationMapper = validation_error, stage: str = "stage") -> None:
    """`validation` turns pydantic's errors into the StageError to report (a stage may pick
    another type for some fields, as the scheduler does for the scene); `stage` names the stage
    in the 503 deadline_exceeded for work its request's deadline cut (runtime/stage_deadline.py)."""

    async def late(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, BudgetExceeded)
        return error_response(deadline_answer(stage, exc))

    async def known(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, StageError)
        return error_response(exc)

    async def invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return error_response(validation(exc.errors()))

    async def http(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, HTTPException)
        # keep the exception's headers (405 carries `Allow`, RFC 9110)
        return error_response(StageError(str(exc.detail), status=exc.status_code, type="http_error"), exc.headers)

    async def unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error", exc_info=exc)
        return error_response(unexpected_error(exc))

    app.add_exception_handler(StageError, known)
    app.add_exception_handler(BudgetExceeded, late)
    app.add_exception_handler(RequestValidationError, invalid)
    app.add_exception_handler(HTTPException, http)
    app.add_exception_handler(Exception, unexpected)
