"""The output one API key may have in flight on this gateway process (frames x joints).

A generation's output is known once it is planned (gateway.validation). Each open body
generation (POST /v1/generate with format json, bvh or glb) holds a lease of its joint-frames until its response ends;
a key whose open generations would pass `GatewaySettings.max_output_joint_frames_per_key`
gets 429 too_much_output + Retry-After. Memory is per process, so the budget is too (the
per-key stream count across replicas is the Redis limiter's, gateway.security.ratelimit).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gateway.errors import GatewayError
from gateway.pipeline.deadline import stage_deadline
from gateway.pipeline.framing import frame_count

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Generation, Pipeline
    from proto.v1.gateway import GenerateRequest


class TooMuchOutput(GatewayError):
    status = 429
    type = "too_much_output"

    def __init__(self, message: str, retry_after_s: int = 2) -> None:
        super().__init__(message, field=None)
        self.retry_after_s = retry_after_s


@dataclass
class Lease:
    budget: OutputBudget
    key: str
    amount: int
    released: bool = False

    def release(self) -> None:
        if not self.released:
            self.released = True
            self.budget._release(self.key, self.amount)


class OutputBudget:
    def __init__(self, limit: int) -> None:
        self.limit = limit
        self._used: dict[str, int] = {}
        self._lock = threading.Lock()

    def used(self, key: str) -> int:
        with self._lock:
            return self._used.get(key, 0)

    def acquire(self, key: str, amount: int) -> Lease:
        with self._lock:
            used = self._used.get(key, 0)
            if used and used + amount > self.limit:
                raise TooMuchOutput(
                    f"this API key's open generations hold {used:,} joint-frames (frames x joints) and this one "
                    f"needs {amount:,}; the limit is {self.limit:,}: retry when one ends")
            self._used[key] = used + amount
        return Lease(self, key, amount)

    def _release(self, key: str, amount: int) -> None:
        with self._lock:
            left = self._used.get(key, 0) - amount
            if left > 0:
                self._used[key] = left
            else:
                self._used.pop(key, None)


def key_of(connection) -> str:  # noqa: ANN001 - a Request or a WebSocket
    """The caller's key id as the security middleware authenticated it ('open' without keys)."""
    principal = getattr(connection.state, "principal", None)
    return getattr(principal, "key_id", None) or "open"


def start_within_budget(pipeline: Pipeline, request: GenerateRequest, budget: OutputBudget | None, key: str,
                        stream: bool | None = None) -> tuple[Generation, Lease | None]:
    """Check and plan `request` (once, with the pipeline's limits), take its lease, start it:
    (generation, lease or None). Blocking; everything it waits on shares one deadline
    (GatewaySettings.stage_deadline_s), entered here only. A stream
    (stream=True, or None and its format is one: gateway.formats) takes no lease: it is paced
    by its key's frames per second instead (gateway.security.streamrate)."""
    from gateway.validation import is_stream

    stream = is_stream(request) if stream is None else stream
    with stage_deadline(pipeline.settings.stage_deadline_s):
        checked = pipeline.check(request, stream=stream)
        if budget is None or stream:
            return pipeline.start(request, plan=checked.plan), None
        # the output's joints: a rig's, when the frames leave on one, else the database's
        njoints = checked.njoints or pipeline.db.skeleton.njoints
        characters = len(getattr(checked.plan, "characters", None) or [None])  # a cast: every character's frames
        amount = frame_count(checked.plan.duration_s, float(request.fps)) * njoints * characters
        lease = budget.acquire(key, amount)
        try:
            return pipeline.start(request, plan=checked.plan), lease
        except BaseException:
            lease.release()
            raise
