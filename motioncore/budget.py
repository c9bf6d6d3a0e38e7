"""A cooperative time budget for CPU-bound work on untrusted input.

A thread cannot be stopped from outside, so work whose cost grows with its input (parsing a
file, building a retargeter, planning over a scene graph) calls `check()` in its loops: past
the deadline of the enclosing `within(seconds)` it raises BudgetExceeded, and the work ends
there instead of running on after its client has gone. The deadline is a context variable,
so it follows a call into the worker thread that runs it (starlette's run_in_threadpool copies
the context) and costs one monotonic clock read per check; outside any `within` `check()`
does nothing. The gateway's request deadline (gateway.pipeline.deadline.stage_deadline) sets
the same variable, so one deadline bounds both waiting on stages and computing here.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_deadline: ContextVar[float | None] = ContextVar("storymotion_work_deadline", default=None)


class BudgetExceeded(TimeoutError):
    """The work ran past its deadline; `what` names the work that was cut."""

    def __init__(self, what: str) -> None:
        super().__init__(f"{what} took longer than the request's deadline")
        self.what = what


@contextmanager
def within(seconds: float | None) -> Iterator[None]:
    """Nested budgets keep the earlier deadline; None: no deadline (the enclosing one, if any)."""
    with until(None if seconds is None else time.monotonic() + seconds):
        yield


@contextmanager
def until(end: float | None) -> Iterator[None]:
    """`within` for an absolute deadline (time.monotonic() seconds, possibly past): a stage
    service fixes it once, when the request arrives, and enters it wherever the work runs."""
    if end is None:
        yield
        return
    current = _deadline.get()
    token = _deadline.set(end if current is None else min(current, end))
    try:
        yield
    finally:
        _deadline.reset(token)


def deadline() -> float | None:
    """The current deadline (time.monotonic() seconds), or None outside a budget."""
    return _deadline.get()


def check(what: str) -> None:
    """Raise BudgetExceeded(what) once the current deadline has passed."""
    end = _deadline.get()
    if end is not None and time.monotonic() > end:
        raise BudgetExceeded(what)
