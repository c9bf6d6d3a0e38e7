"""Running one job: the gateway's pipeline and encoders, with progress and cancellation.

`generate_result` runs in a worker thread (the pipeline is synchronous CPU work); the arq job
function `run_job` (gateway.jobs.worker) drives it from the event loop, writing the progress
to Redis every `progress_interval_s` and stopping the thread when the job is cancelled. The
result is exactly what a direct generation in that format returns (the same encoders).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

from gateway.errors import GatewayError
from gateway.formats import get_format
from gateway.jobs.result_size import check_result_size, result_cap
from gateway.security.limits import Limits
from gateway.validation import check_request, output_limit
from proto.v1.gateway import DoneMessage, GenerateRequest
from proto.v1.jobs import JobReport, JobSpec

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Generation


class JobCancelled(GatewayError):
    """The job's record left 'running' (cancelled by its owner, or expired) while it ran; a
    GatewayError, so error_body reports it (409 cancelled) rather than logging a crash."""

    status = 409
    type = "cancelled"

    def __init__(self) -> None:
        super().__init__("the job was cancelled")


@dataclass
class Progress:
    """Written by the generation thread, read by the event loop."""

    frames: int = 0
    nframes: int = 0

    @property
    def pct(self) -> float:
        return 100.0 * min(self.frames, self.nframes) / self.nframes if self.nframes else 0.0


@dataclass
class Outcome:
    body: bytes
    report: JobReport
    extra: dict = field(default_factory=dict)


class _Tap:
    """A Generation seen through: counts frames, stops on cancel, keeps the done message."""

    def __init__(self, generation: Generation, progress: Progress, cancel: threading.Event) -> None:
        self._g = generation
        self._progress = progress
        self._cancel = cancel
        self.done: DoneMessage | None = None
        self.warnings: list[str] = []
        self.error: BaseException | None = None

    def __getattr__(self, name: str):  # noqa: ANN204 - plan_message, nframes, fps, pipeline, ...
        return getattr(self._g, name)

    def collect(self) -> tuple[list, list, DoneMessage | None]:
        """Generation.collect() through this tap's events (__getattr__ would bypass them)."""
        from gateway.pipeline.orchestrator import Generation

        return Generation.collect(self)  # type: ignore[arg-type]

    def events(self) -> Iterator[tuple[str, object]]:
        try:
            for kind, payload in self._g.events():
                if self._cancel.is_set():
                    raise JobCancelled()
                if kind == "frames":
                    self._progress.frames += payload.nframes  # type: ignore[attr-defined]
                elif kind == "pick":
                    self.warnings += list(getattr(payload, "warnings", []) or [])
                elif kind == "done":
                    self.done = payload  # type: ignore[assignment]
                yield kind, payload
        except BaseException as exc:  # the JSON encoder turns errors into an in-band message
            self.error = exc
            raise


def to_request(spec: JobSpec) -> GenerateRequest:
    data = spec.model_dump(exclude={"idempotency_key"})
    return GenerateRequest.model_validate(data)


def stored_result_cap(pipeline, limits: Limits, max_result_bytes: int | None) -> int:  # noqa: ANN001
    """The cap on a stored result: the setting, or what the largest body allows (result_size)."""
    return result_cap(max_result_bytes, output_limit(pipeline, limits))


def generate_result(pipeline, spec: JobSpec, limits: Limits, progress: Progress, cancel: threading.Event,  # noqa: ANN001
                    max_result_bytes: int | None = None) -> Outcome:
    """Plan, match, blend and encode one job (blocking); raises GatewayError / JobCancelled.
    A result expected above the store's cap (`max_result_bytes`, None: derived) is refused
    once planned, before anything is generated."""
    request = to_request(spec)
    # The same checks as at submission (a record of an older gateway is checked like a new one).
    checked = check_request(pipeline, request, limits)
    njoints = checked.njoints or pipeline.db.skeleton.njoints
    characters = len(getattr(checked.plan, "characters", None) or [None])  # a cast stores every character's frames
    check_result_size(checked.plan.duration_s * characters, float(request.fps), njoints,
                      stored_result_cap(pipeline, limits, max_result_bytes))
    generation = pipeline.start(request, plan=checked.plan)
    if getattr(generation, "cast_story", False):  # several characters: generated whole already
        return _cast_result(generation, spec, progress, cancel)
    try:
        progress.nframes = generation.nframes
        tap = _Tap(generation, progress, cancel)
        # the encoder reads a Generation: the tap is one to it (__getattr__ passes the rest on)
        body = b"".join(get_format(spec.format).encoder(cast("Generation", tap)))
        if tap.error is not None:
            raise tap.error
        if cancel.is_set():
            raise JobCancelled()
        if tap.done is None:
            raise RuntimeError("the generation ended without its 'done' message")
        plan = generation.plan
        done = tap.done
        report = JobReport(
            nframes=done.nframes or generation.nframes, fps=generation.fps, duration_s=plan.duration_s,
            metrics=done.metrics, sources=done.sources, attribution=done.attribution,
            warnings=list(getattr(plan, "warnings", []) or []) + tap.warnings,
            timeline=done.timeline, synthesized_share=done.synthesized_share,
        )
        return Outcome(body=body, report=report)
    finally:
        generation.close()


def _cast_result(generation, spec: JobSpec, progress: Progress, cancel: threading.Event) -> Outcome:  # noqa: ANN001
    """A job of a story with several characters (gateway.pipeline.cast.CastGeneration): its body in
    the job's format; the report's metrics are the worst character's, per metric."""
    from gateway.encoders.cast import encoder_for
    from proto.v1.gateway import Metrics

    try:
        if cancel.is_set():
            raise JobCancelled()
        body = b"".join(encoder_for(generation, get_format(spec.format))(generation))
        runs = generation.runs
        progress.nframes = progress.frames = generation.nframes
        worst = {k: max(float(getattr(r.done.metrics, k)) for r in runs) for k in Metrics.model_fields}
        first = runs[0].done
        report = JobReport(
            nframes=generation.nframes, fps=generation.fps, duration_s=max(r.plan.duration_s for r in runs),
            metrics=Metrics(**worst), sources=[s for r in runs for s in r.done.sources],
            attribution=first.attribution, warnings=list(generation.outcome.warnings),
            timeline=first.timeline, synthesized_share=first.synthesized_share,
        )
        return Outcome(body=body, report=report)
    finally:
        generation.close()
