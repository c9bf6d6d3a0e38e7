"""The one stage error, the one error envelope and the one field-path format of every service.

Every stage (scheduler, retrieval, blender, gateway) raises a `StageError` subclass for what a
caller did wrong or for a stage that cannot answer yet; whatever reports it (an HTTP body, an
NDJSON line, a WebSocket message, the CLI's --json) carries `StageError.envelope()`, the
`ErrorEnvelope` of proto.v1.common, and nothing builds that dict by hand.

Field paths name the offending input as clients write it: names joined by dots, list indices
in brackets, e.g. `scene.locations[2].position`, `batch[3].story`, `plan.segments[0].text`.
`field_path` turns a pydantic error location into one; `validation_error` turns the first of a
pydantic validation's errors into the StageError every validation handler raises.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any, get_args

from proto.v1.common import ErrorBody, ErrorEnvelope
from proto.v1.plan import Obstacle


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


def unexpected_error(exc: BaseException) -> StageError:
    """What a stage reports for an exception that is not a StageError (a bug, not the caller's
    input): a 500 naming only the exception's class; the stage logs the rest."""
    return StageError(f"Unexpected {type(exc).__name__}.", status=500, type="internal_error")


DEADLINE_EXCEEDED = "deadline_exceeded"
DEADLINE_RETRY_AFTER_S = 5


def deadline_message(what: str) -> str:
    return (f"{what} took longer than this request's deadline and was stopped; "
            "send a smaller input, or try again later")


def deadline_error(what: str) -> StageError:
    """CPU-bound work cut by the request's deadline (motioncore.budget): 503 deadline_exceeded +
    Retry-After, naming the work. The same answer whether the stage ran in the gateway's process
    or as its own service (proto.v1.deadline)."""
    return StageError(deadline_message(what), status=503, type=DEADLINE_EXCEEDED,
                      retry_after_s=DEADLINE_RETRY_AFTER_S)


def in_band_error(exc: StageError) -> dict[str, Any]:
    """An error sent inside a stream whose 200 is already out (an NDJSON line): the envelope and
    the status the error would have had as an answer, so the client maps it as it would that."""
    return {**exc.envelope(), "status": exc.status}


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
