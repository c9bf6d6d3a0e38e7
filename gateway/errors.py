"""The one place that maps exceptions to the error envelope {"error": {"type", "message", "field"}}.

Every route raises; nothing else builds error responses. `error_body(exc)` is shared with the
streaming encoders, which put the same body into an in-band "error" message when a failure
happens after the response has started. Every error of every stage is a StageError of one of
the kinds of proto.v1.errors (which hold each kind's type and status); `from_stage` is how both
kinds of stage client (in-process and HTTP) turn one into what the gateway reports, so a
stage's mistake reads the same in either shape. The classes here are those kinds raised by the
gateway itself (GatewayError marks them: they pass `from_stage` as they are).

FastAPI and Starlette are imported only where a response is built: the CLI's generate uses
this module without a web server, and importing FastAPI costs it 0.4 s of its start.
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol, TypeGuard

from pydantic import ValidationError

from gateway.pipeline.stages import request_field
from motioncore.budget import BudgetExceeded
from proto.v1 import errors as kinds
from proto.v1.common import ErrorBody, ErrorEnvelope
from proto.v1.errors import StageError, validation_error

if TYPE_CHECKING:
    from fastapi import FastAPI, Request
    from fastapi.responses import JSONResponse

log = logging.getLogger("storymotion.gateway")


class GatewayError(StageError):
    """An error of the gateway: GatewayError(message, field, status, type), 400 bad_request by default."""

    status = kinds.BadRequest.status
    type = kinds.BadRequest.type


# The kind first, so that its status and type are the ones the class has.
class NotFound(kinds.NotFound, GatewayError):
    pass


class StageUnavailable(kinds.StageUnavailable, GatewayError):
    """A stage cannot be reached (connection refused, timed out, not ready): 503 + Retry-After."""


class StageFailed(kinds.StageFailed, GatewayError):
    """A stage answered with an error that is not the caller's fault: 502."""


class DeadlineExceeded(kinds.DeadlineExceeded, GatewayError):
    """CPU-bound work on the request's input ran past the request's deadline and was stopped
    (motioncore.budget): 503 + Retry-After, naming the work."""


def from_stage(stage: str, exc: StageError, retry_after_s: int | None = None) -> GatewayError:
    """A stage's error as the gateway reports it: a 4xx keeps its status, type and field (named
    as in the gateway's request: the blender's `method` is `blend_method`), work cut by the
    request's deadline keeps its words, any other 503 is the stage being unavailable (Retry-After:
    `retry_after_s`, the gateway's setting, else the stage's), anything else the stage failing
    (502). The gateway's own pass as they are."""
    if isinstance(exc, GatewayError):
        return exc
    if isinstance(exc, kinds.DeadlineExceeded):  # a stage's budget ran out
        return DeadlineExceeded("", exc.retry_after_s, message=exc.message)
    if exc.status == kinds.StageUnavailable.status:  # NotReady, or a 503 of a type we do not know
        retry = retry_after_s if retry_after_s is not None else math.ceil(exc.retry_after_s or 5)
        return StageUnavailable(stage, f"not ready: {exc.message}", max(1, retry))
    if 400 <= exc.status < 500:
        return GatewayError(exc.message, field=request_field(stage, exc.field), status=exc.status, type=exc.type)
    return StageFailed(f"the {stage} stage failed: {exc.message}")


def _is(exc: BaseException, module: str, name: str) -> bool:
    """isinstance against a web-framework class, without importing the framework (if it is not
    imported, none of its exceptions exists)."""
    mod = sys.modules.get(module)
    cls = getattr(mod, name, None) if mod is not None else None
    return cls is not None and isinstance(exc, cls)


class _InvalidRequest(Protocol):
    """pydantic's ValidationError, FastAPI's RequestValidationError."""

    def errors(self) -> Sequence[Mapping[str, Any]]: ...


class _HttpException(Protocol):
    """Starlette's HTTPException (FastAPI's derives from it)."""

    status_code: int
    detail: object
    headers: Mapping[str, str] | None


def _invalid_request(exc: BaseException) -> TypeGuard[_InvalidRequest]:
    return isinstance(exc, ValidationError) or _is(exc, "fastapi.exceptions", "RequestValidationError")


def _http_exception(exc: BaseException) -> TypeGuard[_HttpException]:
    return _is(exc, "starlette.exceptions", "HTTPException")


def error_body(exc: BaseException) -> tuple[int, ErrorBody, dict[str, str]]:
    """(status, body, extra headers) for any exception; unknown ones are a logged 500."""
    if isinstance(exc, StageError):  # the gateway's, or a stage domain's met outside a stage client
        return exc.status, exc.body(), exc.headers()
    if isinstance(exc, BudgetExceeded):
        return error_body(DeadlineExceeded(exc.what))
    if _invalid_request(exc):
        err = validation_error(exc.errors())
        return err.status, err.body(), {}
    if _http_exception(exc):
        # keep the exception's headers (405 carries `Allow`, RFC 9110)
        return (
            exc.status_code,
            ErrorBody(type="http_error", message=str(exc.detail), field=None),
            dict(exc.headers or {}),
        )
    log.exception("internal error", exc_info=exc)
    return 500, ErrorBody(type="internal_error", message="Internal error; it has been logged.", field=None), {}


def error_response(exc: BaseException) -> JSONResponse:
    from fastapi.responses import JSONResponse

    status, body, headers = error_body(exc)
    return JSONResponse(ErrorEnvelope(error=body).model_dump(), status_code=status, headers=headers)


# Declared on every route (`responses=ERROR_RESPONSES`) so the OpenAPI names the envelope.
ERROR_RESPONSES: dict[int | str, dict] = {
    code: {"model": ErrorEnvelope, "description": desc}
    for code, desc in (
        (400, "Bad request"),
        (404, "Not found"),
        (409, "An edit's previous result is stale (another database or model version, or other settings)"),
        (413, "Story too long"),
        (422, "Invalid input; `field` names it"),
        (502, "A stage failed"),
        (503, "A stage is down; see Retry-After"),
    )
}


def install_error_handlers(app: FastAPI) -> None:
    from fastapi.exceptions import RequestValidationError
    from starlette.exceptions import HTTPException as StarletteHTTPException

    async def handle(request: Request, exc: Exception) -> JSONResponse:
        return error_response(exc)

    app.add_exception_handler(StageError, handle)
    app.add_exception_handler(RequestValidationError, handle)
    app.add_exception_handler(StarletteHTTPException, handle)
    app.add_exception_handler(Exception, handle)


def finite(x: float) -> float:
    """NaN/inf -> 0.0 so JSON stays valid (metrics of an empty result)."""
    return float(x) if math.isfinite(x) else 0.0
