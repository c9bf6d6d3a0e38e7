"""The error handlers of the stage services' FastAPI apps (scheduler, retrieval, blender).

Every 4xx/5xx answer of a stage is `StageError.envelope()` (proto.v1.errors): whatever a
route raised goes through `proto.v1.errors.stage_error`, the mapping the gateway's in-process
stage clients use too (the domain's own StageErrors keep their status, type and field; work
cut by the request's deadline is a 503 deadline_exceeded; anything else a logged 500); a
request pydantic rejects is a 422 naming the field in the one path format; an unknown route or
method keeps its status.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from motioncore.budget import BudgetExceeded
from proto.v1.errors import StageError, stage_error, validation_error

ValidationMapper = Callable[[Sequence[Mapping[str, Any]]], StageError]


def error_response(exc: StageError, headers: Mapping[str, str] | None = None) -> JSONResponse:
    return JSONResponse(exc.envelope(), status_code=exc.status, headers={**exc.headers(), **(headers or {})})


def install_error_handlers(app: FastAPI, validation: ValidationMapper = validation_error, stage: str = "stage") -> None:
    """`validation` turns pydantic's errors into the StageError to report (a stage may pick
    another type for some fields, as the scheduler does for the scene); `stage` names the stage
    in the 503 deadline_exceeded for work its request's deadline cut (runtime/stage_deadline.py)."""

    async def raised(_: Request, exc: Exception) -> JSONResponse:
        return error_response(stage_error(exc, stage))

    async def invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return error_response(validation(exc.errors()))

    async def http(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, HTTPException)
        # keep the exception's headers (405 carries `Allow`, RFC 9110)
        return error_response(StageError(str(exc.detail), status=exc.status_code, type="http_error"), exc.headers)

    # StageError and BudgetExceeded by name: Starlette answers them in its exception middleware;
    # the handler of Exception runs in its server-error middleware, which raises again after it.
    app.add_exception_handler(StageError, raised)
    app.add_exception_handler(BudgetExceeded, raised)
    app.add_exception_handler(RequestValidationError, invalid)
    app.add_exception_handler(HTTPException, http)
    app.add_exception_handler(Exception, raised)
