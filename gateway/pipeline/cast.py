"""Generating a story with several characters (proto.v1.cast.CastPlan) through the one pipeline.

Every character's plan goes through `Pipeline.start` exactly as a one-character story does
(retrieval, then the blender, on the request's rig), seeded per character, so each keeps every
guarantee of a single story (arrival, drift, obstacles, foot lock). The characters are
generated at once, on a thread each, but matched in the cast's order: a character's walk is
made to its end first (`Pipeline.start(matched=)`), and the next character's walk avoids the
clips the earlier ones play, over the frames they play them (retrieval's BusyClip), unless both
come from one clause ("Anna and Ben wave"). So no two characters play one captured clip at the
same time, and no character is made again for it. Blending, the frame assembly and the metrics
(most of a run's cost) still run beside the other characters' matching and blending; retrieval's
steps hold the matcher's lock, so the walks were one at a time already.

Why up front and not after: a clip found shared after generation is fixed by generating the
later character again from its checkpoint at the segment that plays it; in a follow or a
"while" that is its first segment, so the whole character would be made twice (1.4-1.9x the
CPU of the characters alone, bench/bench_cast.py). Checkpoints inside a segment would still redo
everything after the shared pick (near frame 0 in a follow), while avoiding the clips during
the walk costs the walk nothing.

Each member's plan is generated with its standing fills on the shared clock (Plan.fills_on_clock):
a fill ends at its planned end, so the time a walk ran late or early does not carry on past it.
Then the story's ties are kept on the generated clock (gateway.pipeline.cast_ties): at each, in
the plans' order, the character that is ahead stands until the other gets there, and its tail is
regenerated from that segment (later by as much as the other, from there on). Then the cast is
checked frame by frame on the shared clock, and what is wrong is regenerated, one character at a
time, until nothing is or the attempts run out (each remaining fault is a warning):

1. Two hips closer than MIN_HIP_SEPARATION_M: one of the two waits (a standing segment) where
   its segment that walks into the other begins, long enough for the other to pass, and is
   regenerated from there on (its plan changes from that segment, so the frames before are the
   same). The yielding one is the later character, or the one walking when the other stands.
   The earliest close passage is waited out first. A wait that leaves it close is tried twice and
   four times as long (a track that lags its plan by seconds meets the other again just after a
   short wait); one that neither lowers the count of close frames nor clears the passage with
   every frame before it is undone, and the other one tries. Each passage has its own budget of
   MAX_FIX_ROUNDS regenerations: a long story of many ties needs a wait at many of them.
   A regenerated character avoids every other character's clips from the segment it changes on.
2. The same captured clip playing for two characters over the same frames: only a wait's
   regeneration can bring it (an earlier character's new times meet a later one's clip); the
   later character is matched again with the other characters' clips excluded.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gateway.errors import GatewayError, StageFailed
from gateway.pipeline.cast_resume import CharacterCheckpoints, exclusions_from, retake_from, spliced
from gateway.pipeline.cast_spacing import busy_clips, clip_overlaps, close_runs, hip_distances, with_wait
from gateway.pipeline.cast_ties import TieClock, on_clock, segment_starts, waited_for
from gateway.pipeline.orchestrator import Generation, Pipeline
from gateway.pipeline.resume import resumable
from motioncore import CANONICAL_FPS
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastMember, CastPlan
from proto.v1.common import SkeletonMessage
from proto.v1.frames import FrameChunk
from proto.v1.gateway import DoneMessage, GenerateRequest
from proto.v1.plan import Plan
from proto.v1.retrieval import BusyClip, Pick

if TYPE_CHECKING:
    from gateway.pipeline.cast_stream import LiveCast, Progress

log = logging.getLogger("storymotion.gateway.cast")

SEED_STRIDE = 1_000_003  # character i's seed: request seed + i * stride (mod 2^31), a prime apart
WAIT_MARGIN_S = 1.0  # a yielding character waits the close frames' span plus this, seconds
MAX_FIX_ROUNDS = 12  # regenerations spent on one close passage before the next is the first
WAIT_GROWTH = (1, 2, 4)  # a wait that leaves the passage close is tried this many times longer
MAX_CAST_ROUNDS = 96  # regenerations of the frame checks, over the whole cast
MAX_TIE_WAITS = 400  # regenerations that keep ties on the clock, over the whole cast


class CastCancelled(Exception):
    """The client of a streamed cast went away: its generation stops."""


def member_seed(seed: int, index: int) -> int:
    """The seed of the cast's `index`-th character (the first keeps the request's)."""
    return (seed + index * SEED_STRIDE) % (2**31)


@dataclass
class CharacterRun:
    """One character generated: its plan as generated, picks, frames (request fps, its rig) and done."""

    member: CastMember
    index: int
    seed: int
    source_plan: Plan  # the plan it was generated from: the member's, with any waits
    skeleton: SkeletonMessage
    fps: float
    picks: list[Pick]
    chunks: list[FrameChunk]
    done: DoneMessage
    busy: list[BusyClip] = field(default_factory=list)  # the clips it was told the others play
    checkpoints: CharacterCheckpoints | None = None  # its stages' checkpoints, for a retake of its tail
    retaken_from: int | None = None  # the segment its last run was generated from (None: whole)
    made_from_frame: int = 0  # the first output frame its last run made (earlier ones: the run before)
    # what its walk avoided, segment by segment: `busy` from the segment it was matched again from,
    # its previous run's before (a whole walk then repeats that run's picks there, as a retake keeps them)
    exclusions: list[BusyClip] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.member.name

    @property
    def plan(self) -> Plan:
        """The plan with every segment's times as generated."""
        return self.done.plan or self.source_plan

    @property
    def nframes(self) -> int:
        return int(sum(c.nframes for c in self.chunks))

    def root_xz(self) -> np.ndarray:
        """(T, 2) hip ground positions at the output frames."""
        if not self.chunks:
            return np.zeros((0, 2))
        return np.concatenate([np.asarray(c.root_positions, np.float64)[:, [0, 2]] for c in self.chunks])

    def segment_at(self, frame: int) -> int:
        """The plan segment the output frame plays (the last one after the character's end)."""
        at = 0
        for c in self.chunks:
            if frame < at + c.nframes:
                return int(c.segment_ids[frame - at])
            at += c.nframes
        return len(self.plan.segments) - 1


@dataclass(frozen=True)
class Spacing:
    """The closest two characters came, over every output frame of the story."""

    min_hip_distance_m: float | None  # None: fewer than two characters with frames
    close_frames: int  # frames with some pair of hips closer than MIN_HIP_SEPARATION_M
    closest_pair: tuple[str, str] | None


@dataclass
class CastOutcome:
    cast: CastPlan
    runs: list[CharacterRun]
    spacing: Spacing
    warnings: list[str]
    regenerations: int  # character generations after the first pass
    regenerated_frames: int = 0  # output frames those made (a retake makes only its tail)
    tie_waits: int = 0  # of the regenerations, those that kept a tie on the clock


def _close_frames(runs: list[CharacterRun]) -> tuple[int, dict[tuple[int, int], list[tuple[int, int]]]]:
    """Frames where some pair is too close, and the close runs of every pair (i < j)."""
    nframes = max((r.nframes for r in runs), default=0)
    any_close = np.zeros(nframes, dtype=bool)
    pairs: dict[tuple[int, int], list[tuple[int, int]]] = {}
    tracks = [r.root_xz() for r in runs]
    for i in range(len(runs)):
        for j in range(i + 1, len(runs)):
            if not len(tracks[i]) or not len(tracks[j]):
                continue
            d = hip_distances(tracks[i], tracks[j])
            runs_ij = close_runs(d, MIN_HIP_SEPARATION_M)
            if runs_ij:
                pairs[(i, j)] = runs_ij
                any_close[: len(d)] |= d < MIN_HIP_SEPARATION_M
    return int(any_close.sum()), pairs


def _earliest_close(pairs: dict[tuple[int, int], list[tuple[int, int]]]) -> float:
    """The first frame of the close runs `_close_frames` gives (inf when there is none)."""
    return min((spans[0][0] for spans in pairs.values()), default=math.inf)


def spacing_of(runs: list[CharacterRun]) -> Spacing:
    tracks = [r.root_xz() for r in runs]
    best, pair = math.inf, None
    for i in range(len(runs)):
        for j in range(i + 1, len(runs)):
            if len(tracks[i]) and len(tracks[j]):
                d = float(hip_distances(tracks[i], tracks[j]).min())
                if d < best:
                    best, pair = d, (runs[i].name, runs[j].name)
    close, _ = _close_frames(runs)
    return Spacing(None if pair is None else round(best, 4), close, pair)


class CastGenerator:
    """Generates a CastPlan with a Pipeline (see the module docstring)."""

    def __init__(self, pipeline: Pipeline, request: GenerateRequest, cast: CastPlan, *,
                 workers: int | None = None, retakes: bool = True, progress: Progress | None = None,
                 cancelled: threading.Event | None = None) -> None:
        if request.previous is not None:
            raise GatewayError("`previous` edits a one-character result; a story with several characters is "
                               "generated whole", field="previous", status=422, type="validation_error")
        self.pipeline = pipeline
        # every character's events are recorded whole: the JSON form needs nothing else
        self.request = request.model_copy(update={"format": "json"})
        self.cast = cast
        self.workers = max(1, min(len(cast.characters), workers if workers is not None else len(cast.characters)))
        self.warnings: list[str] = list(cast.warnings)
        self.regenerations = 0
        self.tie_waits = 0
        # a regeneration redoes only the tail from the segment it changes (cast_resume) where the
        # stages can go on from a checkpoint: in-process stages, frames on the database's skeleton
        self.retakes = retakes and resumable(pipeline) and request.rig is None
        self.regenerated_frames = 0  # output frames the regenerations made (a retake: its tail)
        self.progress = progress  # the first pass's events as they come (a streamed cast)
        self._refused: set[int] = set()  # runs a stream forbade to match again (ids)
        self.cancelled = cancelled
        # each character's first-pass picks, as soon as its walk is made (the next one's walk avoids them)
        self._matched: list[Future[list[Pick]]] = []

    # ---------------------------------------------------------------- one character
    def run(self, index: int, plan: Plan, busy: list[BusyClip] | None = None, *,
            previous: CharacterRun | None = None, segment: int | None = None,
            matched: Callable[[list[Pick]], None] | None = None) -> CharacterRun | None:
        """Generate character `index` from `plan`; with `previous` and `segment`, only from that
        segment on where the stages can go on from `previous`'s checkpoint there (cast_resume),
        else whole. None: a regeneration a stream forbids (it would change frames already sent).
        `matched`: given the character's picks once its walk is made, before its frames."""
        member = self.cast.characters[index]
        seed = member_seed(self.request.seed, index)
        request = self.request.model_copy(update={"seed": seed})
        retake = None
        if previous is not None and segment is not None and self.retakes:
            retake = retake_from(previous.checkpoints, segment, self.pipeline.settings.transition_frames,
                                 float(request.fps))
        if previous is not None and self.progress is not None and not self.progress.allows(
                0 if retake is None else retake.from_frame):
            log.info("%s is not generated again from segment %s: frames before it were sent", member.name, segment)
            return None
        store = CharacterCheckpoints() if self.retakes else None
        exclude = list(busy or []) if previous is None or segment is None else \
            exclusions_from(previous.exclusions, list(busy or []), segment)
        try:
            generation = self.pipeline.start(request, plan=plan, exclude=exclude or None, record=store, retake=retake,
                                             matched=matched)
        except RuntimeError as e:  # the checkpoint does not fit the new picks: the whole character again
            log.warning("%s: no retake from segment %s (%s); generated whole", member.name, segment, e)
            retake = None
            generation = self.pipeline.start(request, plan=plan, exclude=exclude or None, record=store,
                                             matched=matched)
        with generation:
            picks, chunks, done = self._collect(generation, index if previous is None else None)
            skeleton = generation.skeleton
        if done is None:
            raise StageFailed(f"the generation of {member.name!r} stopped before its end")
        if retake is not None:
            assert previous is not None
            picks, chunks = spliced(retake, previous.picks, previous.chunks, picks, chunks)
            done = done.model_copy(update={"from_frame": 0, "changed_segment": None})
            store = retake.store
        return CharacterRun(member, index, seed, plan, skeleton, float(request.fps), picks, chunks, done,
                            list(busy or []), store, None if retake is None else retake.segment,
                            0 if retake is None else retake.from_frame, exclude)

    def _collect(self, generation: Generation,
                 first_pass: int | None) -> tuple[list[Pick], list[FrameChunk], DoneMessage | None]:
        """Generation.collect(), stopping when the cast is cancelled; a first pass's events also
        go to `progress` as they come (gateway.pipeline.cast_stream sends the final ones on)."""
        def observe(kind: str, payload: object) -> None:
            if self.cancelled is not None and self.cancelled.is_set():
                raise CastCancelled("the client went away")
            if first_pass is not None and self.progress is not None and kind != "done":
                self.progress.add(first_pass, kind, payload)

        collected = generation.collect(observe)
        if first_pass is not None and self.progress is not None:
            self.progress.finish(first_pass)
        return collected

    # ---------------------------------------------------------------- the cast
    def generate(self) -> CastOutcome:
        members = self.cast.characters
        self._matched = [Future() for _ in members]
        if self.workers > 1:
            with ThreadPoolExecutor(self.workers, thread_name_prefix="cast") as pool:
                futures = [pool.submit(self._first_pass, i, on_clock(m.plan)) for i, m in enumerate(members)]
                runs = [f.result() for f in futures]
        else:
            runs = [self._first_pass(i, on_clock(m.plan)) for i, m in enumerate(members)]
        if self.progress is not None:
            self.progress.start_fixing(runs)  # a stream: the frames it may send before the fixes
        self._keep_ties(runs)
        rounds = self.regenerations + MAX_CAST_ROUNDS
        tried: set[tuple[int, int, int]] = set()  # (yielder, other, first close frame) waits already undone
        # each close passage has its own budget: the tracks drift off the shared clock over a long
        # story, so a story of many ties needs a wait at many of them
        passage, spent = self._first_close(runs), 0
        while spent < MAX_FIX_ROUNDS and self.regenerations < rounds:
            before = self.regenerations
            if not self._fix_clips(runs) and not self._fix_spacing(runs, tried):
                break
            now = self._first_close(runs)
            spent = 0 if now > passage else spent + self.regenerations - before
            passage = now
        self._report(runs)
        for run in runs:
            run.checkpoints = None  # no retake after the checks: the stages' states go
        return CastOutcome(self.cast, runs, spacing_of(runs), self.warnings, self.regenerations,
                           self.regenerated_frames, self.tie_waits)

    def _keep_ties(self, runs: list[CharacterRun]) -> None:
        """Each tie of the story, in the plans' order, put back on its planned offset: the
        character ahead stands until the other is there (gateway.pipeline.cast_ties)."""
        clock = TieClock(self.cast)
        starts = [segment_starts(r.picks) for r in runs]
        for pair in clock.pairs:
            if self.tie_waits >= MAX_TIE_WAITS:
                break
            wait = clock.wait_for(pair, starts, [r.source_plan for r in runs])
            if wait is None:
                continue
            run = runs[wait.character]
            plan = waited_for(run.source_plan, wait, run.name, runs[wait.other].name)
            log.info(plan.warnings[-1])
            again = self._regenerate(runs, wait.character, plan, wait.segment)
            if again is None:  # a stream sent frames it would change: the frame checks see what stays
                continue
            runs[wait.character] = again
            starts[wait.character] = segment_starts(again.picks)
            clock.inserted(wait.character, wait.segment)
            self.tie_waits += 1

    def _first_pass(self, index: int, plan: Plan) -> CharacterRun:
        """Character `index` walked avoiding the clips the characters before it play, when they
        play them (it waits for their walks; a pool runs them in order, so an earlier one has
        started); its picks are handed on as soon as its own walk is made."""
        done = self._matched[index]
        try:
            earlier = [(f.result(), self.cast.characters[k].plan) for k, f in enumerate(self._matched[:index])]
            run = self.run(index, plan, busy_clips(earlier, plan), matched=done.set_result)
        except BaseException as e:
            if not done.done():  # the later characters' threads wait for it: they stop too
                done.set_exception(e)
            raise
        assert run is not None  # only a regeneration can be refused
        return run

    def _others(self, runs: list[CharacterRun], index: int, plan: Plan) -> list[BusyClip]:
        """The others' clips, as busy for `plan` (its segments: the clauses it shares with them)."""
        return busy_clips([(r.picks, r.plan) for r in runs if r.index != index], plan)

    def _regenerate(self, runs: list[CharacterRun], index: int, plan: Plan, segment: int) -> CharacterRun | None:
        """Character `index` generated again from `plan`, whose segments before `segment` are its
        current run's: from that segment on where it can be (a retake), else whole; None where a
        stream forbids it."""
        # the others' clips stay excluded whatever the reason for the new run
        run = self.run(index, plan, self._others(runs, index, plan), previous=runs[index], segment=segment)
        if run is None:
            return None
        self.regenerations += 1
        self.regenerated_frames += run.nframes - run.made_from_frame
        return run

    def _fix_clips(self, runs: list[CharacterRun]) -> bool:
        """Regenerate the later character of the first pair sharing a clip at the same time."""
        for j in range(1, len(runs)):
            for i in range(j):
                if clip_overlaps(runs[i].picks, runs[i].plan, runs[j].picks, runs[j].plan):
                    if self._busy_covers(runs[j], runs[i]) or id(runs[j]) in self._refused:
                        continue  # matched with these clips excluded already (retrieval had nothing else), or refused
                    log.info("%s and %s play the same clip at once: %s matched again", runs[i].name, runs[j].name,
                             runs[j].name)
                    again = self._regenerate(runs, j, runs[j].source_plan, self._first_shared(runs, j))
                    if again is None:
                        self._refused.add(id(runs[j]))
                        continue
                    runs[j] = again
                    return True
        return False

    @staticmethod
    def _first_shared(runs: list[CharacterRun], j: int) -> int:
        """The first segment of character j that plays a clip another plays at once: it is matched
        again from there, its earlier segments walked with the exclusions they had (cast_resume.exclusions_from)."""
        return min(o.segment_b for i in range(len(runs)) if i != j
                   for o in clip_overlaps(runs[i].picks, runs[i].plan, runs[j].picks, runs[j].plan))

    @staticmethod
    def _busy_covers(run: CharacterRun, other: CharacterRun) -> bool:
        """Whether `run` was walked avoiding every clip `other` plays now (then a clip they share
        is one retrieval had no other candidate for: matching again would give the same)."""
        def key(b: BusyClip) -> tuple[int, int, int, int, int | None]:
            return b.clip_id, b.start_frame, b.stop_frame, b.start_segment, b.stop_segment

        told = {key(b) for b in run.busy}
        return all(key(b) in told for b in busy_clips([(other.picks, other.plan)], run.source_plan))

    @staticmethod
    def _first_close(runs: list[CharacterRun]) -> float:
        """The first frame where some pair is too close (inf when none is)."""
        return _earliest_close(_close_frames(runs)[1])

    def _fix_spacing(self, runs: list[CharacterRun], tried: set[tuple[int, int, int]]) -> bool:
        """One wait for the earliest close passage of some pair; True when the cast changed."""
        close, pairs = _close_frames(runs)
        if not close:
            return False
        passages = sorted(((span, pair) for pair, spans in pairs.items() for span in spans), key=lambda sp: sp[0][0])
        for (first, last), (i, j) in passages:
            for yielder, other in self._yield_order(runs, i, j, first):
                key = (yielder, other, first)
                if key in tried:
                    continue
                tried.add(key)
                changed = self._wait(runs, yielder, other, first, last, close)
                if changed:
                    return True
        return False

    def _yield_order(self, runs: list[CharacterRun], i: int, j: int, frame: int) -> list[tuple[int, int]]:
        """Who waits first: the later character, unless it stands there and the other walks."""
        def walking(k: int) -> bool:
            run = runs[k]
            return frame < run.nframes and run.plan.segments[run.segment_at(frame)].kind == "locomotion"

        if not walking(j) and walking(i):
            return [(i, j), (j, i)]
        return [(j, i), (i, j)]

    def _wait(self, runs: list[CharacterRun], yielder: int, other: int, first: int, last: int, close: int) -> bool:
        run = runs[yielder]
        if first >= run.nframes:
            return False
        plan = run.plan
        seg = run.segment_at(first)
        # wait where the walk that leads into the other begins (a standing character cannot step back)
        while seg >= 0 and plan.segments[seg].kind != "locomotion":
            seg -= 1
        if seg < 0:
            return False
        wait_s = (last - first + 1) / run.fps + WAIT_MARGIN_S
        name, other_name = run.name, runs[other].name
        # a track that lags its plan by seconds meets the other again just after a short wait, so
        # the wait grows until the passage is clear
        for factor in WAIT_GROWTH:
            nframes = int(math.ceil(wait_s * factor * CANONICAL_FPS))
            why = (f"{name} waits {nframes / CANONICAL_FPS:.1f} s before segment {seg} ({plan.segments[seg].text!r}) "
                   f"to let {other_name} pass: their hips came within {MIN_HIP_SEPARATION_M} m")
            # the source plan (the same segments; the generated one has its locomotion ends moved to
            # the arrivals): retrieval times the segments after the wait again
            candidate = self._regenerate(runs, yielder, with_wait(run.source_plan, seg, nframes, why), seg)
            if candidate is None:
                return False
            trial = [*runs[:yielder], candidate, *runs[yielder + 1:]]
            after, trial_pairs = _close_frames(trial)
            log.info("%s; close frames %d -> %d", why, close, after)
            # kept when fewer frames are close, or as few and this passage is clear with every
            # frame before it (the tail is regenerated: the next round waits at the next passage)
            if after < close or (after == close and _earliest_close(trial_pairs) > last):
                runs[yielder] = candidate
                return True
        return False  # kept out: the other one may do better

    def _report(self, runs: list[CharacterRun]) -> None:
        close, pairs = _close_frames(runs)
        for (i, j), spans in pairs.items():
            frames = sum(b - a + 1 for a, b in spans)
            self.warnings.append(
                f"{runs[i].name} and {runs[j].name} come within {MIN_HIP_SEPARATION_M} m of each other on "
                f"{frames} frames (from frame {spans[0][0]}); no wait of either kept them apart")
        for j in range(1, len(runs)):
            for i in range(j):
                for o in clip_overlaps(runs[i].picks, runs[i].plan, runs[j].picks, runs[j].plan):
                    self.warnings.append(
                        f"{runs[i].name} and {runs[j].name} both play clip {o.clip_id} over frames "
                        f"{o.first}-{o.stop - 1}: no other candidate clip fits {runs[j].name}'s segment {o.segment_b}")
        for run in runs:
            for w in run.source_plan.warnings[len(run.member.plan.warnings):]:
                self.warnings.append(w)


# formats a story with several characters can be served in (the others hold one skeleton)
CAST_FORMATS = ("json", "ndjson", "sse", "glb")


def check_cast_format(fmt: str) -> None:
    if fmt not in CAST_FORMATS:
        raise GatewayError(
            f"format {fmt!r} holds one character and this story has several; use one of {', '.join(CAST_FORMATS)} "
            "(`storymotion generate -o out.bvh` writes one BVH per character)",
            field="format", status=422, type="validation_error")


def start_cast(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan, *,
               stream: bool | None = None) -> CastGeneration | LiveCast:
    """Pipeline.start for a CastPlan. A stream (NDJSON, SSE; `stream` True: the WebSocket) sends
    each character's frames as they are final, while the cast is generated and checked
    (gateway.pipeline.cast_stream); the other formats, and streams whose stages cannot go on
    from a checkpoint, have every character generated and checked before any output."""
    from gateway.pipeline.cast_stream import start_live_cast

    check_cast_format(request.format)
    workers = getattr(pipeline.settings, "cast_workers", None)
    live = start_live_cast(pipeline, request, cast, workers, stream)
    if live is not None:
        return live
    return CastGeneration(pipeline, request, generate_cast(pipeline, request, cast, workers=workers))


def generate_cast(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan, *,
                  workers: int | None = None, retakes: bool = True) -> CastOutcome:
    """Every character of `cast` generated and checked together (CastGenerator)."""
    return CastGenerator(pipeline, request, cast, workers=workers, retakes=retakes).generate()




class CastGeneration:
    """A story with several characters, generated whole (what Pipeline.start returns for a
    CastPlan): every character's frames are made and checked before the first byte, so its
    formats state their lengths up front like BVH and GLB do (gateway.encoders.cast)."""

    cast_story = True

    def __init__(self, pipeline: Pipeline, request: GenerateRequest, outcome: CastOutcome) -> None:
        self.pipeline = pipeline
        self.request = request
        self.outcome = outcome
        self.fps = float(request.fps)
        self.nframes = max((r.nframes for r in outcome.runs), default=0)
        self.frames_sent = 0
        self.first_frame_s: float | None = None
        self.cancelled = threading.Event()  # the routes set it when the client goes (nothing runs by then)

    @property
    def runs(self) -> list[CharacterRun]:
        return self.outcome.runs

    def close(self) -> None:
        self.cancelled.set()  # every character's generation was closed when it ended

    def __enter__(self) -> CastGeneration:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = [
    "CAST_FORMATS", "SEED_STRIDE", "CastGeneration", "CastGenerator", "CastOutcome", "CharacterRun", "Spacing",
    "check_cast_format", "generate_cast", "member_seed", "start_cast",
]
