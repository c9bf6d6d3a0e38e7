"""The request's deadline as it crosses from the gateway to a stage service: one header.

`X-StoryMotion-Deadline-Ms: <milliseconds>` on every stage call (the scheduler's POST, the
retrieval stream, the blender WebSocket's handshake) is the time the stage may spend on its
CPU-bound work before its first answer: planning, matching up to the first pick, blending up to
the first frames. A duration, not a timestamp: the two machines' clocks need not agree, and the
stage counts it from when the header arrived. A stage runs that work under
motioncore.budget from it and, past it, answers 503 `deadline_exceeded`
(proto.v1.errors.deadline_error), the error the embedded shape gives. Without the header a
stage has no deadline (a caller that sets none: the CLI's batch runs, the evaluations).
"""

from __future__ import annotations

import math

DEADLINE_HEADER = "X-StoryMotion-Deadline-Ms"
# A day: longer than any request waits; a larger value is a malformed header, not a deadline.
MAX_DEADLINE_MS = 86_400_000


def deadline_header(seconds: float) -> dict[str, str]:
    """The header for `seconds` left (rounded down to whole milliseconds, at least 0)."""
    ms = 0 if not math.isfinite(seconds) or seconds <= 0 else min(MAX_DEADLINE_MS, int(seconds * 1000.0))
    return {DEADLINE_HEADER: str(ms)}


def parse_deadline_ms(value: str | None) -> float | None:
    """The header's value -> seconds (None when absent); ValueError naming the rule when it is
    not a whole number of milliseconds in 0..MAX_DEADLINE_MS."""
    if value is None:
        return None
    text = value.strip()
    if not text.isascii() or not text.isdigit() or len(text) > len(str(MAX_DEADLINE_MS)):
        raise ValueError(f"{DEADLINE_HEADER} must be a whole number of milliseconds, 0 to {MAX_DEADLINE_MS}")
    ms = int(text)
    if ms > MAX_DEADLINE_MS:
        raise ValueError(f"{DEADLINE_HEADER} must be a whole number of milliseconds, 0 to {MAX_DEADLINE_MS}")
    return ms / 1000.0
