"""A story with several characters streamed: each character's frames go out as they are final.

The characters' first pass runs on its threads as for a whole cast (gateway.pipeline.cast), and
reports its picks and frames here as they come. Frames before the *final horizon* H (output
frames) go out, and from then on no regeneration may change them:

- every fault of the first pass (two hips too close, a clip played by two at once, a tie off its
  planned offset, where the one ahead will stand: gateway.pipeline.cast_ties) is at or after
  G = min(the frames every unfinished character has made, the first fault seen so far); a
  finished character stands at its last frame;
- a fault at frame f makes a character go on again from the segment that plays at f, or from
  the walk before it (a wait goes where the walk into the other begins): a retake of its tail
  (gateway.pipeline.cast_resume) keeps its frames before restart(c, f) = that segment's first
  frame - the transition - the foot lock's look-ahead, and restart(c, f) does not decrease with f;
so H = min(G, restart(c, G) for every character c) is never crossed by a fix of the first pass's
faults. A fault a regeneration makes could ask for a restart before H: the generator refuses it
(`Progress.allows`), tries the other character, and what stays is a warning, as for any fault it
cannot fix. Where a regeneration cannot be a retake (HTTP stages, a rig), nothing streams early
(`streams_live`). After the first pass the generator sets H itself, from all the frames, before
its first fix, so the stream and the fixes agree on it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from gateway.pipeline.cast import CastCancelled, CastGenerator, CastOutcome, CharacterRun
from gateway.pipeline.cast_spacing import clip_overlaps, hip_distances
from gateway.pipeline.cast_ties import TieClock, first_tie_fault
from gateway.pipeline.edits import FOOT_LOCK_LOOKAHEAD, output_from_frame
from gateway.pipeline.framing import frame_count
from gateway.pipeline.resume import resumable
from motioncore import CANONICAL_FPS
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastPlan
from proto.v1.frames import FrameChunk
from proto.v1.gateway import GenerateRequest, PlanMessage
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick

log = logging.getLogger("storymotion.gateway.cast")

STREAMED_FORMATS = ("ndjson", "sse")  # and the WebSocket, whatever its format says
RECHECK_FRAMES = 15  # the horizon is computed again once the slowest character made this many more frames


@dataclass
class FirstPass:
    """One character's first pass so far (the stream's copy: the lists only grow)."""

    picks: list[Pick]
    chunks: list[FrameChunk]
    nframes: int = 0
    finished: bool = False

    def root_xz(self) -> np.ndarray:
        if not self.chunks:
            return np.zeros((0, 2))
        return np.concatenate([np.asarray(c.root_positions, np.float64)[:, [0, 2]] for c in self.chunks])

    def segments(self) -> np.ndarray:
        """(T,) the segment each output frame made so far plays."""
        if not self.chunks:
            return np.zeros(0, np.int64)
        return np.concatenate([np.asarray(c.segment_ids, np.int64) for c in self.chunks])


class Progress:
    """The first pass's picks and frames as every character's thread makes them, and the horizon
    the stream has sent up to (thread-safe)."""

    def __init__(self, plans: list[Plan], transition_frames: int, fps: float, ties: TieClock | None = None) -> None:
        self.plans = plans
        self.ties = ties  # the story's ties: one off its offset is a fault (the one ahead will stand)
        self.transition_frames = transition_frames
        self.fps = fps
        self.parts = [FirstPass([], []) for _ in plans]
        self.cond = threading.Condition()
        self.version = 0  # bumped at every change
        self.floor = 0  # output frames before it may be sent: no regeneration changes them
        self.fixing = False  # the first pass is over: the floor no longer moves

    def add(self, index: int, kind: str, payload: object) -> None:
        with self.cond:
            part = self.parts[index]
            if kind == "pick":
                part.picks.append(payload)  # type: ignore[arg-type]
            elif kind == "frames":
                part.chunks.append(payload)  # type: ignore[arg-type]
                part.nframes += payload.nframes  # type: ignore[attr-defined]
            self.version += 1
            self.cond.notify_all()

    def finish(self, index: int) -> None:
        with self.cond:
            self.parts[index].finished = True
            self.version += 1
            self.cond.notify_all()

    def snapshot(self) -> list[FirstPass]:
        with self.cond:
            return [FirstPass(list(p.picks), list(p.chunks), p.nframes, p.finished) for p in self.parts]

    def advance(self) -> int:
        """The stream's step: the horizon of the first pass so far becomes the floor (unless the
        fixes have begun); the floor."""
        parts = self.snapshot()
        h = final_horizon(parts, self.plans, self.transition_frames, self.fps, self.ties)
        with self.cond:
            if not self.fixing and h > self.floor:
                self.floor = h
            return self.floor

    def start_fixing(self, runs: list) -> None:
        """The first pass is over (`runs`, every character's whole): the floor from all its frames, fixed."""
        parts = [FirstPass(list(r.picks), list(r.chunks), r.nframes, True) for r in runs]
        h = final_horizon(parts, self.plans, self.transition_frames, self.fps, self.ties)
        with self.cond:
            self.fixing = True
            self.floor = max(self.floor, h)
            self.version += 1
            self.cond.notify_all()

    def allows(self, restart: int) -> bool:
        """True when a regeneration that keeps the frames before `restart` changes none sent."""
        with self.cond:
            return restart >= self.floor


def restart_frame(part: FirstPass, plan: Plan, frame: int, transition_frames: int, fps: float) -> int:
    """The earliest output frame a fault at output frame `frame` (or later) can make this character
    generate again from (see the module docstring)."""
    segments = part.segments()
    if frame <= 0 or not part.picks or not len(segments):
        return 0
    at = min(frame - 1, len(segments) - 1)  # frame - 1: the frame at `frame` itself may be made again
    native = (frame - 1) * CANONICAL_FPS / fps
    playing = [p.segment_index for p in part.picks if p.output_start_frame <= native]
    seg = min(int(segments[at]), playing[-1] if playing else 0)  # a re-match: the pick playing there on
    walk = seg
    while walk >= 0 and plan.segments[walk].kind != "locomotion":
        walk -= 1
    seg = seg if walk < 0 else walk  # a wait: before the walk that leads there (none: it cannot wait)
    if seg <= 0:
        return 0
    start = next((p.output_start_frame for p in part.picks if p.segment_index >= seg), None)
    if start is None:
        last = part.picks[-1]
        start = last.output_start_frame + last.clip.nframes
    return output_from_frame(max(0, start - transition_frames - FOOT_LOCK_LOOKAHEAD), fps)


def first_fault(parts: list[FirstPass], plans: list[Plan], upto: int, fps: float,
                ties: TieClock | None = None) -> int | None:
    """The first output frame before `upto` with two hips too close, one clip played by two or
    (with `ties`) a character standing for a tie."""
    first: int | None = None
    tie = None if ties is None else first_tie_fault(ties, [p.picks for p in parts], plans)
    if tie is not None and (tie_frame := int(tie * fps // CANONICAL_FPS)) < upto:
        first = tie_frame
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            a, b = parts[i], parts[j]
            if not a.nframes or not b.nframes:
                continue
            d = hip_distances(a.root_xz()[:upto], b.root_xz()[:upto])[:upto]
            close = np.flatnonzero(d < MIN_HIP_SEPARATION_M)
            if len(close):
                first = int(close[0]) if first is None else min(first, int(close[0]))
            for o in clip_overlaps(a.picks, plans[i], b.picks, plans[j]):
                f = int(o.first * fps // CANONICAL_FPS)
                if f < upto:
                    first = f if first is None else min(first, f)
    return first


def final_horizon(parts: list[FirstPass], plans: list[Plan], transition_frames: int, fps: float,
                  ties: TieClock | None = None) -> int:
    """H of the first pass so far: no fix of its faults changes a frame before it (the module docstring)."""
    made = [p.nframes for p in parts if not p.finished]
    upto = min(made) if made else max((p.nframes for p in parts), default=0)
    fault = first_fault(parts, plans, upto, fps, ties)
    g = upto if fault is None else min(upto, fault)
    if g <= 0:
        return 0
    if fault is None and not made:
        return upto  # all made, nothing to fix: every frame is final
    return min(g, *(restart_frame(p, plan, g, transition_frames, fps) for p, plan in zip(parts, plans, strict=True)))


def streams_live(generator: CastGenerator) -> bool:
    """Frames go out before the checks end only where every regeneration keeps the frames before its restart."""
    return generator.retakes and resumable(generator.pipeline)


class LiveCast:
    """What Pipeline.start gives for a streamed cast: the generation runs on its own thread, and
    `horizons()` says, as the characters' frames come, up to where they are final."""

    cast_story = True
    live = True

    def __init__(self, generator: CastGenerator) -> None:
        self.generator = generator
        self.pipeline = generator.pipeline
        self.request: GenerateRequest = generator.request
        self.cast: CastPlan = generator.cast
        self.fps = float(self.request.fps)
        self.progress = Progress([m.plan for m in self.cast.characters], self.pipeline.settings.transition_frames,
                                 self.fps, TieClock(self.cast))
        self.cancelled = threading.Event()
        generator.progress, generator.cancelled = self.progress, self.cancelled
        self.outcome: CastOutcome | None = None
        self.error: BaseException | None = None
        self.frames_sent = 0
        self.first_frame_s: float | None = None
        self.started = time.perf_counter()
        self._ended = threading.Event()
        self._thread = threading.Thread(target=self._generate, name="cast-stream", daemon=True)
        self._thread.start()

    def _generate(self) -> None:
        try:
            self.outcome = self.generator.generate()
        except CastCancelled:
            pass
        except BaseException as e:  # noqa: BLE001 - handed to the stream, which reports it in band
            self.error = e
        finally:
            self._ended.set()
            with self.progress.cond:
                self.progress.version += 1
                self.progress.cond.notify_all()

    def wait_started(self) -> None:
        """Return once every character made its first pick or frames (what a stage refuses at the
        start is then an error before the response, as for one character), or raise its error."""
        with self.progress.cond:
            self.progress.cond.wait_for(lambda: self._ended.is_set() or all(
                p.picks or p.chunks or p.finished for p in self.progress.parts))
        if self.error is not None:
            raise self.error

    @property
    def names(self) -> list[str]:
        return [m.name for m in self.cast.characters]

    @property
    def seeds(self) -> list[int]:
        from gateway.pipeline.cast import member_seed

        return [member_seed(self.request.seed, i) for i in range(len(self.cast.characters))]

    def plan_messages(self) -> list[PlanMessage]:
        """Each character's plan as planned (its `done` carries it as generated, with any wait)."""
        skeleton = self.pipeline.db.skeleton_message()
        return [PlanMessage(plan=m.plan, skeleton=skeleton, nframes=frame_count(m.plan.duration_s, self.fps),
                            fps=self.fps, timing="planned", character=m.name) for m in self.cast.characters]

    def horizons(self) -> Iterator[tuple[int, list[FirstPass]]]:
        """(H, the first pass so far) each time H grows; ends when the generation has (raises its error)."""
        last_h, seen, checked_at = 0, -1, -RECHECK_FRAMES
        while True:
            def changed(since: int = seen) -> bool:
                return self.progress.version != since or self._ended.is_set()

            with self.progress.cond:
                self.progress.cond.wait_for(changed, timeout=1.0)
                seen = self.progress.version
                fixing = self.progress.fixing
            if self._ended.is_set() or self.cancelled.is_set():
                break
            if not fixing:
                made = [p.nframes for p in self.progress.parts if not p.finished]
                slowest = min(made) if made else None
                if slowest is not None and slowest - checked_at < RECHECK_FRAMES:
                    continue
                checked_at = slowest if slowest is not None else checked_at
            h = self.progress.advance()
            if h > last_h:
                last_h = h
                yield h, self.progress.snapshot()
        if self.error is not None:
            raise self.error

    @property
    def runs(self) -> list[CharacterRun]:
        if self.outcome is None:
            raise RuntimeError("the cast is still being generated")
        return self.outcome.runs

    @property
    def nframes(self) -> int:
        """The longest character's frames: as generated once the cast is, the plans' estimate before."""
        if self.outcome is None:
            return max((frame_count(m.plan.duration_s, self.fps) for m in self.cast.characters), default=0)
        return max((r.nframes for r in self.runs), default=0)

    def close(self) -> None:
        self.cancelled.set()
        self._thread.join(timeout=30.0)

    def __enter__(self) -> LiveCast:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_live_cast(pipeline, request: GenerateRequest, cast: CastPlan, workers: int | None,  # noqa: ANN001
                    stream: bool | None = None) -> LiveCast | None:
    """A LiveCast when the request is a stream (`stream`; None: its format says) and its frames
    can go out early, else None."""
    if not (request.format in STREAMED_FORMATS if stream is None else stream):
        return None
    generator = CastGenerator(pipeline, request, cast, workers=workers)
    if not streams_live(generator):
        return None
    live = LiveCast(generator)
    try:
        live.wait_started()
    except BaseException:
        live.close()
        raise
    return live


__all__ = ["FirstPass", "LiveCast", "Progress", "STREAMED_FORMATS", "final_horizon", "first_fault", "restart_frame",
           "start_live_cast", "streams_live"]
