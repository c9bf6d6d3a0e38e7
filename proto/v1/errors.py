"""The one stage error, its kinds, the one error envelope and the one field-path format.

Every stage (scheduler, retrieval, blender, gateway) raises a `StageError` for what a caller did
wrong or for a stage that cannot answer; whatever reports it (an HTTP body, an NDJSON line, a
WebSocket message, the CLI's --json) carries `StageError.envelope()`, the `ErrorEnvelope` of
proto.v1.common, and nothing builds that dict by hand.

Each failure kind is one class here with one wire `type` and one HTTP status (`KINDS`); a
domain's own errors subclass them (a blender's unknown clip is a `NotFound`). `stage_error(exc,
stage)` is the one mapping of any exception a stage raised to what it reports, used alike by
the stage services (HTTP handlers, the blender's WebSocket, retrieval's in-band line) and the
gateway's in-process stage clients, so one failure reads the same in every deployment shape;
`received_error` turns a reported one back into its kind on the gateway's side of the wire.

Field paths name the offending input as clients write it: names joined by dots, list indices
in brackets, e.g. `scene.locations[2].position`, `batch[3].story`, `plan.segments[0].text`.
`field_path` turns a pydantic error location into one; `validation_error` turns the first of a
pydantic validation's errors into the StageError every validation handler raises.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any, get_args

from pydantic import BaseModel, ConfigDict, Field

from motioncore.budget import BudgetExceeded
from proto.v1.common import ErrorBody, ErrorEnvelope
from proto.v1.plan import Obstacle

log = logging.getLogger("storymotion.errors")


class StageError(Exception):
    """An error a stage reports: HTTP `status`, machine `type`, a `message` a person can act on,
    the offending input `field` (a field path, or None) and, for 429 / 503, `retry_after_s`.

    Subclasses set `status` and `type` as class attributes; the constructor may override both.
    """

    status: int = 422
    type: str = "validation_error"
    retry_after_s: float | None = None

    def __init__(
        self,
        message: str,
        field: str | None = None,
        status: int | None = None,
        type: str | None = None,  # the wire name
        retry_after_s: float | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        if status is not None:
            self.status = status
        if type is not None:
            self.type = type
        if retry_after_s is not None:
            self.retry_after_s = retry_after_s

    def body(self) -> ErrorBody:
        return ErrorBody(type=self.type, message=self.message, field=self.field)

    def envelope(self) -> dict[str, Any]:
        """{"error": {"type", "message", "field"}}, the wire shape of ErrorEnvelope."""
        return error_envelope(self.type, self.message, self.field)

    def headers(self) -> dict[str, str]:
        """Retry-After (whole seconds, at least 1) when the error says when to come back."""
        if self.retry_after_s is None:
            return {}
        return {"Retry-After": str(max(1, math.ceil(self.retry_after_s)))}


DEADLINE_RETRY_AFTER_S = 5
NOT_READY_RETRY_AFTER_S = 5


class BadRequest(StageError):
    """The request itself is malformed (a header, a message frame): 400."""

    status = 400
    type = "bad_request"


class NotFound(StageError):
    """The request names something this service does not hold (a clip, a scene, a job): 404."""

    status = 404
    type = "not_found"


class Conflict(StageError):
    """The request is for another state of this service (another database version): 409."""

    status = 409
    type = "conflict"


class UnknownBlendMethod(StageError):
    """A blend method this deployment does not offer (unknown, or its checkpoint not loaded): 422."""

    status = 422
    type = "unknown_blend_method"


class NotReady(StageError):
    """A stage still loading its models or index (or that failed to load them): 503 + Retry-After."""

    status = 503
    type = "not_ready"
    retry_after_s = NOT_READY_RETRY_AFTER_S


def deadline_message(what: str) -> str:
    return (f"{what} took longer than this request's deadline and was stopped; "
            "send a smaller input, or try again later")


class DeadlineExceeded(StageError):
    """CPU-bound work cut by the request's deadline (motioncore.budget): 503 + Retry-After,
    naming the work; the same answer whether the stage ran in the gateway's process or as its
    own service (proto.v1.deadline). `message`: words already written for it, kept."""

    status = 503
    type = "deadline_exceeded"
    retry_after_s = DEADLINE_RETRY_AFTER_S

    def __init__(self, what: str, retry_after_s: float | None = None, *, message: str | None = None) -> None:
        super().__init__(message or deadline_message(what), retry_after_s=retry_after_s)


class InternalError(StageError):
    """A stage's bug, not the caller's input: 500, naming only the exception's class (the rest
    is in the stage's log)."""

    status = 500
    type = "internal_error"


class StageFailed(StageError):
    """A stage answered with an error that is not the caller's fault (its internal error, a
    reply outside the protocol, a broken stream): the gateway's 502."""

    status = 502
    type = "stage_error"


class StageUnavailable(StageError):
    """A stage cannot be reached (connection refused, timed out, not ready): the gateway's 503 +
    Retry-After, naming the stage."""

    status = 503
    type = "stage_unavailable"

    def __init__(self, stage: str, detail: str, retry_after_s: int = NOT_READY_RETRY_AFTER_S) -> None:
        super().__init__(f"The {stage} stage is unavailable: {detail}. Try again in {retry_after_s} s.",
                         retry_after_s=retry_after_s)
        self.stage = stage


# Every kind: one wire type, one status. `StageError` itself is the 422 validation_error.
KINDS: tuple[type[StageError], ...] = (
    StageError, BadRequest, NotFound, Conflict, UnknownBlendMethod, NotReady, DeadlineExceeded,
    InternalError, StageFailed, StageUnavailable,
)
_KIND_OF_TYPE: dict[str, type[StageError]] = {kind.type: kind for kind in KINDS}
DEADLINE_EXCEEDED = DeadlineExceeded.type


def deadline_error(what: str) -> StageError:
    """CPU-bound work cut by the request's deadline: DeadlineExceeded naming the work."""
    return DeadlineExceeded(what)


def unexpected_error(exc: BaseException) -> StageError:
    """What a stage reports for an exception that is not a StageError (a bug, not the caller's
    input): a 500 naming only the exception's class; the stage logs the rest."""
    return InternalError(f"Unexpected {type(exc).__name__}.")


def stage_error(exc: BaseException, stage: str) -> StageError:
    """What the stage `stage` reports for an exception its work raised, in every shape: a
    StageError as it is; work cut by the request's deadline (motioncore.budget) a
    DeadlineExceeded naming the stage's work; anything else a bug (the caller's input was
    validated on the way in), logged here with its traceback: InternalError, naming only its
    class."""
    if isinstance(exc, StageError):
        return exc
    if isinstance(exc, BudgetExceeded):
        return DeadlineExceeded(f"the {stage} stage's work ({exc.what})")
    log.error("the %s stage failed", stage, exc_info=exc)
    return unexpected_error(exc)


def received_error(status: int, body: ErrorBody) -> StageError:
    """An error a stage reported (HTTP answer, in-band line or message) as its kind again: the
    kind its type names when the status agrees, else a StageError with that status and type
    (a domain's own type, e.g. the scheduler's unknown_location)."""
    kind = _KIND_OF_TYPE.get(body.type)
    if kind is not None and kind.status == status and kind not in (DeadlineExceeded, StageUnavailable):
        return kind(body.message, body.field)
    if kind is DeadlineExceeded and status == kind.status:
        return DeadlineExceeded("", message=body.message)
    return StageError(body.message, body.field, status=status, type=body.type)


class InBandError(BaseModel):
    """An error sent inside a stream whose 200 is already out (a line of retrieval's NDJSON pick
    stream): the envelope's body and the status the error would have had as an answer, so the
    client maps it as it would that."""

    model_config = ConfigDict(extra="forbid")

    status: int = Field(
        default=422, ge=400, le=599,
        description="The HTTP status the same error answers with before the stream starts "
        "(404 unknown clip, 409 another database, 422 bad input, 503 not ready or past the deadline).",
    )
    error: ErrorBody = Field(description="What went wrong and, for bad input, which field.")

    @classmethod
    def of(cls, exc: StageError) -> InBandError:
        return cls(status=exc.status, error=exc.body())

    def stage_error(self) -> StageError:
        """The error as its kind (received_error)."""
        return received_error(self.status, self.error)


def error_envelope(type: str, message: str, field: str | None = None) -> dict[str, Any]:
    """The envelope of an error that is not raised (a middleware's 401, a server's 408)."""
    return ErrorEnvelope(error=ErrorBody(type=type, message=message, field=field)).model_dump()


# Where a request's value came from: the first part of a FastAPI error location, not a field.
_REQUEST_PARTS = frozenset({"body", "query", "path", "header", "cookie"})
# Union members pydantic puts into a location: a Tag named after its model ('JobCreateBatch'),
# a validator's label ('function-after[...]'), or an obstacle's discriminator value ('circle').
_UNION_LABEL = re.compile(r"^[A-Z][A-Za-z0-9]*$|\[")
_UNION_TAGS = frozenset(
    tag for member in get_args(get_args(Obstacle)[0]) for tag in get_args(member.model_fields["kind"].annotation)
)


def field_path(loc: Sequence[object], prefix: str = "") -> str | None:
    """A pydantic error location -> its field path: ('body', 'scene', 'locations', 0, 'position')
    -> 'scene.locations[0].position'; `prefix` goes in front ('scene' + ('bounds', 'min', 0) ->
    'scene.bounds.min[0]'). None for an empty path (the whole input)."""
    parts = list(loc)
    if parts and parts[0] in _REQUEST_PARTS:
        parts = parts[1:]
    out = prefix
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif isinstance(part, str) and (part in _UNION_TAGS or _UNION_LABEL.search(part)):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out or None


def validation_error(errors: Sequence[Mapping[str, Any]], prefix: str = "") -> StageError:
    """The first of pydantic's `errors()` as a 422 'validation_error' naming its field."""
    first = errors[0] if errors else {"loc": (), "msg": "invalid request"}
    field = field_path(first.get("loc", ()), prefix)
    return StageError(f"{field or 'request'}: {first.get('msg', 'invalid value')}", field)
