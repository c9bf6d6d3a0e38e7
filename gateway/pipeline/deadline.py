"""One deadline for everything a request waits on before its first byte.

`with stage_deadline(seconds):` around planning, opening the pick stream and the first frames;
the HTTP stage clients (gateway.pipeline.http) cut every connect, read and retry to what is
left of it and answer StageUnavailable (503 naming the stage) when it has passed, so a hung
stage costs a client one deadline (GatewaySettings.stage_deadline_s), not each retry's read
timeout. Resolving a stage's host name is part of its connect (gateway.pipeline.resolve):
getaddrinfo has no timeout of its own. A context variable: it follows the call into the thread that runs it, and the
stream read later (outside the block) keeps the per-item read timeout. It is motioncore.budget's
variable: CPU-bound work on the request's input (parsing a rig, planning) checks the same
deadline in its loops and stops there (BudgetExceeded, a 503 deadline_exceeded). A stage run as
its own service gets what is left in a header on every call (`stage_headers`, proto.v1.deadline)
and does the same.
"""

from __future__ import annotations

import time

from motioncore.budget import deadline, within
from proto.v1.deadline import deadline_header

# Nested deadlines keep the earlier one; None: no deadline.
stage_deadline = within


def remaining() -> float | None:
    """Seconds left of the current deadline (may be <= 0), or None outside one."""
    end = deadline()
    return None if end is None else end - time.monotonic()


def bounded(timeout: float) -> float:
    """`timeout`, cut to what is left of the deadline (at least 1 ms)."""
    left = remaining()
    return timeout if left is None else max(0.001, min(timeout, left))


# A stage service is given less than what is left (a quarter, at most 1 s, kept back), so that
# its own 503 deadline_exceeded reaches the gateway before the gateway stops waiting for it.
REPLY_SHARE = 0.25
REPLY_MAX_S = 1.0


def stage_headers() -> dict[str, str]:
    """The deadline header (proto.v1.deadline) for a stage call now; {} outside a deadline."""
    left = remaining()
    if left is None:
        return {}
    return deadline_header(left - min(REPLY_MAX_S, REPLY_SHARE * max(0.0, left)))
