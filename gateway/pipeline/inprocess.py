"""Stage clients that call the domain objects in this process (embedded mode)."""

from __future__ import annotations

import contextlib
import inspect
import threading
from collections.abc import Callable, Generator, Iterable, Iterator
from typing import TYPE_CHECKING, ParamSpec, TypeVar

from gateway.errors import from_stage
from gateway.pipeline.stages import Backend, BlendSegment
from proto.v1.cast import CastPlan
from proto.v1.errors import stage_error
from proto.v1.frames import FrameChunk
from proto.v1.plan import GaitSpeed, Plan, Scene
from proto.v1.plan_input import PlanInput
from proto.v1.retrieval import BusyClip, Pick, StartPose

if TYPE_CHECKING:  # the domain packages load models; an HTTP-mode gateway never imports them
    from services.blender.domain import Blender
    from services.blender.domain.blend import StreamState
    from services.retrieval.domain import MotionMatcher
    from services.retrieval.domain.segment_walker import WalkCheckpoint
    from services.scheduler.domain import Scheduler


T = TypeVar("T")
P = ParamSpec("P")


def as_gateway_error(exc: BaseException, stage: str) -> BaseException:
    """A stage's error -> what the HTTP client raises for the stage's answer to the same error:
    what the stage service reports for it (proto.v1.errors.stage_error: a bug is an internal
    error, so the stage failed: 502), through the one mapper. Not an Exception
    (KeyboardInterrupt): unchanged."""
    if not isinstance(exc, Exception):
        return exc
    return from_stage(stage, stage_error(exc, stage))


def _call(stage: str, fn: Callable[P, T], *args: P.args, **kwargs: P.kwargs) -> T:
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # converted, or re-raised unchanged
        converted = as_gateway_error(exc, stage)
        if converted is exc:
            raise
        raise converted from exc


def _stream(stage: str, it: Iterator[T], lock: threading.Lock | None = None) -> Generator[T, None, None]:
    try:
        while True:
            try:
                if lock is None:
                    item = next(it)
                else:
                    with lock:
                        item = next(it)
            except StopIteration:
                return
            except Exception as exc:
                converted = as_gateway_error(exc, stage)
                if converted is exc:
                    raise
                raise converted from exc
            yield item
    finally:
        close = getattr(it, "close", None)
        if close is not None:
            close()


def _takes(fn: Callable, name: str) -> bool:
    """True when `fn` takes a keyword argument `name`."""
    try:
        return name in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


class PrefetchedPicks:
    """A pick stream whose first pick is already made (so bad input fails before the response)."""

    def __init__(self, source: Iterable[Pick]) -> None:
        self._source = source  # closed by close(): a generator, ReadAheadPicks, an HTTP stream
        self._it = iter(source)
        self._first: list[Pick] = []
        self.walk_checkpoints: dict | None = None  # InProcessRetrieval: segment -> the walk at its start
        try:
            with contextlib.suppress(StopIteration):
                self._first.append(next(self._it))
        except BaseException:
            self.close()
            raise

    def __iter__(self) -> Iterator[Pick]:
        while self._first:
            yield self._first.pop()
        yield from self._it

    def close(self) -> None:
        # The source first: closing an HTTP stream also wakes a reader blocked in another thread
        # (the distributed blender's sender), whose generator cannot be closed from here.
        for obj in (self._source, self._it):
            close = getattr(obj, "close", None)
            if close is not None:
                try:
                    close()
                except ValueError:  # "generator already executing": its own thread finishes it
                    pass


# Concurrent generations share one domain object per stage. The scheduler and the matcher keep
# caches (scene graphs, text candidates) that are plain dicts, so each call into them holds the
# stage's lock; one step is short (a plan, one pick), so generations still interleave. The
# blender's state is per stream (its model is read-only), so it runs unlocked.


class InProcessScheduler:
    name = "scheduler"

    def __init__(self, scheduler: Scheduler, gait_speeds: list[GaitSpeed] | None = None) -> None:
        self._scheduler = scheduler
        self._lock = threading.Lock()
        self.gait_speeds = gait_speeds  # the database's measured speeds, sent with every plan

    def plan(
        self, story: str, scene: Scene, backend: Backend, vocabulary: list[str] | None,
        gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        speeds = gait_speeds if gait_speeds is not None else self.gait_speeds
        # only when there is a table: stand-in schedulers (tests) need not know the argument
        extra = {} if speeds is None else {"gait_speeds": speeds}
        with self._lock:
            return _call(self.name, self._scheduler.plan, story, scene, backend=backend, vocabulary=vocabulary,
                         **extra)

    def plan_story(
        self, story: str, scene: Scene, backend: Backend, vocabulary: list[str] | None,
        gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan | CastPlan:
        """`plan`, or a CastPlan for a story with several characters (Scheduler.plan_story)."""
        if not hasattr(self._scheduler, "plan_story"):  # a stand-in scheduler (tests): one character
            return self.plan(story, scene, backend, vocabulary, gait_speeds)
        speeds = gait_speeds if gait_speeds is not None else self.gait_speeds
        extra = {} if speeds is None else {"gait_speeds": speeds}
        with self._lock:
            return _call(self.name, self._scheduler.plan_story, story, scene, backend=backend, vocabulary=vocabulary,
                         **extra)

    def plan_input(
        self, plan: PlanInput, scene: Scene, vocabulary: list[str] | None, gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        speeds = gait_speeds if gait_speeds is not None else self.gait_speeds
        with self._lock:
            return _call(self.name, self._scheduler.plan_input, plan, scene, vocabulary, speeds)

    def ready(self) -> bool:
        return True


class InProcessRetrieval:
    name = "retrieval"

    def __init__(self, matcher: MotionMatcher) -> None:
        self._matcher = matcher
        self._lock = threading.Lock()
        # match(resume=) and the stream's walk_checkpoints (gateway.pipeline.resume), when the
        # matcher records them (a stand-in matcher may not)
        self.resumable = _takes(matcher.match_plan, "record")

    @property
    def matcher(self) -> MotionMatcher:
        """The domain object (evaluation reads its start frames; it is not locked here)."""
        return self._matcher

    def match(
        self, plan: Plan, seed: int, start: StartPose | None = None, exclude: list[BusyClip] | None = None, *,
        resume: WalkCheckpoint | None = None,
    ) -> PrefetchedPicks:
        """resume: a walk checkpoint of this stream's `walk_checkpoints` (the picks from its
        segment on); the stream records one at each segment's start."""
        record: dict = {}
        extra: dict = {"exclude": exclude} if exclude else {}
        if self.resumable:
            extra.update(resume=resume, record=record)
        with self._lock:
            picks = _call(self.name, self._matcher.match_plan, plan, seed=seed, start=start, **extra)
        stream = PrefetchedPicks(_stream(self.name, iter(picks), self._lock))
        stream.walk_checkpoints = record if self.resumable else None
        return stream

    def vocabulary(self) -> list[str]:
        with self._lock:
            vocab = _call(self.name, self._matcher.vocabulary)
        return list(getattr(vocab, "captions", vocab))

    def model_version(self) -> str | None:
        """The matcher's model version (MotionMatcher.model_version); None for a stand-in matcher."""
        return getattr(self._matcher, "model_version", None)

    def ready(self) -> bool:
        return True


class ResumableFrames:
    """The blender's frames (stage errors converted) with the domain stream's snapshot()."""

    def __init__(self, run, frames: Generator[FrameChunk, None, None]) -> None:  # noqa: ANN001 - blend.BlendRun
        self._run = run
        self._frames = frames

    def __iter__(self) -> Iterator[FrameChunk]:
        return self

    def __next__(self) -> FrameChunk:
        return next(self._frames)

    def close(self) -> None:
        self._frames.close()

    def snapshot(self) -> StreamState | None:
        """The stream's state while it waits for its next pick (blend.BlendRun.snapshot); None
        when the domain stream cannot say."""
        snapshot = getattr(self._run, "snapshot", None)
        return snapshot() if snapshot is not None else None


class InProcessBlender:
    name = "blender"

    def __init__(self, blender: Blender) -> None:
        self._blender = blender
        # blend(resume=) and the stream's snapshot() (gateway.pipeline.resume), when the domain
        # blender has them (a stand-in may not)
        self.resumable = _takes(blender.blend_stream, "resume")

    @property
    def blender(self) -> Blender:
        """The domain object (evaluation's blending ablation, the foot-lock benchmark)."""
        return self._blender

    def blend(self, segments: Iterable[BlendSegment], method: str, transition_frames: int, *,
              resume: StreamState | None = None) -> ResumableFrames:
        """resume: what an earlier stream's snapshot() gave when it asked for the pick `segments` starts with."""
        extra = {"resume": resume} if resume is not None else {}
        run = _call(self.name, self._blender.blend_stream, segments, method=method,
                    transition_frames=transition_frames, **extra)
        return ResumableFrames(run, _stream(self.name, iter(run)))

    def methods(self) -> list[str] | None:
        """The blend methods this blender has (None: it does not say; the first chunk checks)."""
        methods = getattr(self._blender, "methods", None)
        return list(methods) if methods is not None else None

    def ready(self) -> bool:
        return True
