"""plan -> match -> blend as a pipeline of streams.

`Pipeline.start(request)` does everything that can fail because of the request or a stage
that is down *before* the response begins: resolve the scene, plan, open the pick stream.
The `Generation` it returns is then a lazy stream of events: retrieval's picks are pulled one
at a time only when the blender asks for the next segment, and frames leave as soon as the
blender yields them, so the first frame does not wait for the last pick. Closing the
generation (the client went away) closes the blender's and retrieval's generators at once.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from gateway.errors import GatewayError, StageFailed
from gateway.metrics import Delivered, MetricsAccumulator
from gateway.pipeline.edits import EditPicks, ResultIdentity, output_from_frame, result_identity, tail_of
from gateway.pipeline.framing import FrameAssembler, frame_count
from gateway.pipeline.resume import Recorder, ResumeCache, ResumeFrom, inherited, recorder_for, restore, resume_point
from gateway.pipeline.stages import BlendSegment, Stages
from gateway.pipeline.timeline import revised_plan, segment_frames, segment_timings
from gateway.rigs import RigStore, retarget_events, skeleton_message
from gateway.scenes import SceneStore
from gateway.security.limits import Limits
from gateway.settings import GatewaySettings
from gateway.validation import Checked, check_request
from motioncore import CANONICAL_FPS
from motioncore.skeleton import Skeleton
from proto.v1.cast import CastPlan
from proto.v1.common import SkeletonMessage
from proto.v1.frames import FrameChunk
from proto.v1.gateway import DoneMessage, GenerateRequest, PlanMessage, SourceClip
from proto.v1.plan import ARRIVAL_RADIUS_M, Plan
from proto.v1.retrieval import BusyClip, Pick, StartPose

if TYPE_CHECKING:
    from gateway.pipeline.cast_resume import CharacterCheckpoints, Retake
    from motioncore.retarget import Retargeter
    from motioncore.rig import Rig

log = logging.getLogger("storymotion.gateway.pipeline")


@dataclass
class DatabaseView:
    """What the gateway itself needs from the motion database (read-only)."""

    version: str
    skeleton: Skeleton
    feet: tuple[int, ...]
    rest_foot_heights_m: np.ndarray  # (F,) metres, each foot joint's height at rest
    clip_names: list[tuple[str, str]]  # clip id -> (name, dataset)
    attribution: str
    licences: dict[str, str] = field(default_factory=dict)  # dataset -> licence
    rig: Rig | None = None  # the skeleton in its T-pose (GLB rest, retargeting); None: a stand-in database

    @classmethod
    def from_database(cls, db) -> DatabaseView:  # noqa: ANN001 - motiondb.MotionDatabase
        from gateway.metrics import rest_foot_heights
        from gateway.rigs import database_rig

        feet = tuple(db.body_parts.feet)
        rest = rest_foot_heights(db.positions, db.contacts, feet)
        return cls(
            version=db.version,
            skeleton=db.skeleton,
            feet=feet,
            rest_foot_heights_m=rest,
            rig=database_rig(db.skeleton, db.positions, db.rotations, db.root_positions, rest),
            clip_names=[(c.name, c.dataset) for c in db.clips],
            attribution=db.summary()["attribution"],
            licences=dict(db.summary().get("licences", {})),
        )

    def skeleton_message(self) -> SkeletonMessage:
        sk = self.skeleton
        return SkeletonMessage(
            joint_names=list(sk.joint_names),
            parents=list(sk.parents),
            offsets_m=[[float(v) for v in row] for row in sk.offsets],
            end_sites_m={int(k): [float(v) for v in e] for k, e in sk.end_sites.items()},
            fps=CANONICAL_FPS,
        )


@dataclass
class Counters:
    """Live numbers of the pipeline (tests and /readyz read them)."""

    active: int = 0
    started: int = 0
    completed: int = 0
    cancelled: int = 0
    frames_out: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, **deltas: int) -> None:
        with self.lock:
            for k, v in deltas.items():
                setattr(self, k, getattr(self, k) + v)


# Events of a generation: ("pick", Pick) | ("frames", FrameChunk at the output fps) | ("done", DoneMessage)
Event = tuple[str, object]


class PickList:
    """Picks already made, as the closeable stream a Generation reads (with the walk's
    checkpoints of the stream they came from, if it recorded any: gateway.pipeline.resume)."""

    def __init__(self, picks: list[Pick], walk_checkpoints: dict | None = None) -> None:
        self._picks = picks
        self.walk_checkpoints = walk_checkpoints

    @property
    def picks(self) -> list[Pick]:
        return list(self._picks)

    def __iter__(self) -> Iterator[Pick]:
        return iter(self._picks)

    def close(self) -> None:
        pass


def walked_to_the_end(stream) -> PickList:  # noqa: ANN001 - an iterable of Pick with close()
    """Every pick of a retrieval stream, made now (the stream closed), as a PickList."""
    try:
        made = list(stream)
    finally:
        stream.close()
    return PickList(made, getattr(stream, "walk_checkpoints", None))


class Generation:
    def __init__(
        self,
        pipeline: Pipeline,
        request: GenerateRequest,
        plan: Plan,
        picks,  # noqa: ANN001 - an iterable of Pick with close()
        started: float,
        *,
        prematch: bool = False,
        retargeter=None,  # noqa: ANN001 - motioncore.retarget.Retargeter: frames leave on its rig
        identity: ResultIdentity | None = None,
        resume: ResumeFrom | None = None,  # an edit: go on from the previous result's checkpoint
        recorder: Recorder | None = None,  # record this generation's checkpoints (gateway.pipeline.resume)
    ) -> None:
        self.pipeline = pipeline
        # what the result says of itself (hash, input plan) and, for an edit, where it starts
        self.identity = identity or ResultIdentity()
        from_native = getattr(picks, "from_native", 0)  # EditPicks: the first native frame that may differ
        self.request = request
        self.retargeter = retargeter
        # A locomotion segment lasts until the character arrives, so the plan's times are
        # estimates (timeline module). prematch: every pick is made before the first frame,
        # for results that state their frame count first (BVH): their plan and frame count
        # are then as generated. Otherwise frames stream while picks
        # are made; the plan message says its times are planned, and `done` carries them
        # as generated.
        self.planned = plan
        self.prematched = prematch
        if prematch:
            made = list(picks)
            picks.close()
            self.bounds: list[tuple[int, int]] | None = segment_frames(made, len(plan.segments))
            plan = revised_plan(plan, self.bounds) if made else plan
            picks = PickList(made)
        else:
            self.bounds = None
        self.plan = plan
        self.fps = float(request.fps)
        # prematched: exact; streamed: the plan's estimate until `done`
        self.nframes = frame_count(plan.duration_s, self.fps)
        self.native_nframes = frame_count(plan.duration_s, CANONICAL_FPS)
        self.skeleton = pipeline.db.skeleton_message() if retargeter is None else skeleton_message(
            retargeter.target.skeleton, CANONICAL_FPS)
        self.cancelled = threading.Event()
        self.started = started
        self.first_frame_s: float | None = None
        self.frames_sent = 0  # frames handed to the encoder so far (the key's stream pacing reads it)
        self._picks = picks
        self.from_frame = output_from_frame(from_native, self.fps)
        self._events: Iterator[Event] | None = None
        self._closed = False
        self._finished = False
        self._pending: deque[Pick] = deque()  # picks handed to the blender, not yet reported
        self._synthesized = 0  # native frames the blender generated
        self._picks_seen: list[Pick] = []
        self._assembler = FrameAssembler(
            self.nframes if prematch else None, self.fps, CANONICAL_FPS, pipeline.settings.frames_per_message
        )
        db = pipeline.db
        self._metrics = MetricsAccumulator(  # measured on what is delivered: the request's rig, if any
            db.skeleton, db.feet, self.plan, db.rest_foot_heights_m, self.native_nframes if prematch else None,
            delivered=None if self.retargeter is None else Delivered.retargeted(self.retargeter),
        )
        self._recorder = recorder
        self._replay: list[FrameChunk] = []
        resumed = {}
        if resume is not None:
            if resume.from_frame != self.from_frame:
                raise RuntimeError(f"the edit starts at frame {self.from_frame}, its checkpoint at {resume.from_frame}")
            self._replay = restore(self, resume)
            resumed = {"resume": resume.checkpoint.blend}
        # Opened now (a blender that is down fails before the response starts); lazy after.
        self._frames_in = pipeline.stages.blender.blend(
            self._segments(), request.blend_method, pipeline.settings.transition_frames, **resumed
        )
        # The first chunk is made now, too: whatever the first segment trips on (a blend
        # method the blender lacks, a clip it refuses) is then a 4xx, not a broken stream.
        # It is what the first frame waits for anyway, so the first frame is not delayed.
        try:
            self._first_chunk: FrameChunk | None = next(self._frames_in, None)
        except BaseException:
            self._release()
            raise

    def plan_message(self) -> PlanMessage:
        return PlanMessage(
            plan=self.plan,
            skeleton=self.skeleton,
            nframes=self.nframes,
            fps=self.fps,
            timing="generated" if self.prematched else "planned",
            from_frame=self.from_frame,
        )

    def events(self) -> Iterator[Event]:
        if self._events is None:
            self._events = self._run()
            if self.retargeter is not None:  # frames leave on the request's rig
                self._events = retarget_events(self._events, self.retargeter)
        return self._events

    def collect(self, observe: Callable[[str, object], None] | None = None,
                ) -> tuple[list[Pick], list[FrameChunk], DoneMessage | None]:
        """Run to the end: every pick and frame chunk, in order, and the done message (None when
        the events stopped before it). `observe(kind, payload)` sees each event first (it may
        raise to stop the run)."""
        picks: list[Pick] = []
        chunks: list[FrameChunk] = []
        done: DoneMessage | None = None
        for kind, payload in self.events():
            if observe is not None:
                observe(kind, payload)
            if kind == "pick":
                picks.append(payload)  # type: ignore[arg-type]
            elif kind == "frames":
                chunks.append(payload)  # type: ignore[arg-type]
            elif kind == "done":
                done = payload  # type: ignore[assignment]
        return picks, chunks, done

    def _segments(self) -> Iterator[BlendSegment]:
        version = self.pipeline.db.version
        for pick in self._picks:
            if self.cancelled.is_set():
                return
            if pick.clip.db_version != version:
                raise StageFailed(f"retrieval answered for database {pick.clip.db_version}, the gateway has {version}")
            if self._recorder is not None:
                self._recorder.before_pick(self, pick)
            self._pending.append(pick)
            self._picks_seen.append(pick)
            yield BlendSegment(clip=pick.clip, segment_index=pick.segment_index, layer=pick.layer)

    def _run(self) -> Iterator[Event]:
        pending = self._pending
        known = self.prematched
        assembler, metrics = self._assembler, self._metrics
        first = [] if self._first_chunk is None else [self._first_chunk]
        self._first_chunk = None
        try:
            for out in self._replay:  # an edit resumed at a checkpoint: the frames it had already made
                yield from self._frames(out, record=False)
            for chunk in itertools.chain(first, self._frames_in):
                while pending:
                    yield from self._pick(pending.popleft())
                if chunk.synthesized is not None:
                    owed = max(0, self.native_nframes - chunk.start_frame) if known else chunk.nframes
                    self._synthesized += int(np.count_nonzero(chunk.synthesized[:owed]))
                metrics.push(chunk)
                for out in assembler.push(chunk):
                    yield from self._frames(out)
                if assembler.done or self.cancelled.is_set():
                    break
            while pending:
                yield from self._pick(pending.popleft())
            if not self.cancelled.is_set():
                for out in assembler.finish():
                    yield from self._frames(out)
                yield ("done", self._done(self._picks_seen, metrics, assembler.emitted))
                self._finished = True
                if self._recorder is not None:
                    self._recorder.commit(self)
        finally:
            self._release()

    def _release(self) -> None:
        close = getattr(self._frames_in, "close", None)
        try:
            if close is not None:
                close()
        finally:
            self._picks.close()

    def _pick(self, pick: Pick) -> Iterator[Event]:
        changed = self.identity.changed_segment
        if changed is None or pick.segment_index >= changed:  # an edit reports the changed segments' picks
            yield ("pick", pick)

    def _frames(self, chunk: FrameChunk, record: bool = True) -> Iterator[Event]:
        if record and self._recorder is not None:
            self._recorder.output(chunk)
        if self.from_frame > chunk.start_frame:  # an edit: the previous result's frames are not sent
            chunk = tail_of(chunk, self.from_frame)
            if chunk.nframes == 0:
                return
        if self.first_frame_s is None:
            self.first_frame_s = time.perf_counter() - self.started
        self.pipeline.counters.add(frames_out=chunk.nframes)
        self.frames_sent += chunk.nframes
        yield ("frames", chunk)

    def _done(self, picks: list[Pick], metrics: MetricsAccumulator, emitted: int) -> DoneMessage:
        names = self.pipeline.db.clip_names
        order: dict[int, SourceClip] = {}
        for pick in picks:
            cid = pick.clip.clip_id
            if cid not in order:
                name, dataset = names[cid] if cid < len(names) else (f"clip {cid}", "unknown")
                licence = self.pipeline.db.licences.get(dataset)
                order[cid] = SourceClip(clip_id=cid, name=name, dataset=dataset, segments=[], licence=licence)
            if pick.segment_index not in order[cid].segments:
                order[cid].segments.append(pick.segment_index)
        if self.bounds is None:  # streamed: the times are known now
            self.bounds = segment_frames(picks, len(self.planned.segments))
            if picks:
                self.plan = revised_plan(self.planned, self.bounds)
                metrics.plan = self.plan
            self.nframes = emitted
            self.native_nframes = frame_count(self.plan.duration_s, CANONICAL_FPS)
        timeline = segment_timings(self.planned, self.plan, self.bounds, metrics.hip_xz(), ARRIVAL_RADIUS_M)
        native = max(self.native_nframes, 1)
        return DoneMessage(
            plan=self.plan,
            metrics=metrics.result(),
            sources=list(order.values()),
            attribution=self.pipeline.db.attribution,
            nframes=self.nframes,
            timeline=timeline,
            synthesized_frames=self._synthesized,
            synthesized_share=round(self._synthesized / native, 4),
            input_plan=self.identity.input_plan,
            content_hash=self.identity.content_hash,
            from_frame=self.from_frame,
            changed_segment=self.identity.changed_segment,
        )

    @property
    def output_rig(self) -> Rig | None:  # None for a stand-in database
        """The rig the frames are on: the request's, or the database's."""
        return self.pipeline.db.rig if self.retargeter is None else self.retargeter.target

    def close(self) -> None:
        """Stop generating and release the stages' streams (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self.cancelled.set()
        try:
            if self._events is not None:
                self._events.close()  # type: ignore[attr-defined]
            self._release()  # also when the event stream never started
        finally:
            c = self.pipeline.counters
            c.add(active=-1, **({"completed": 1} if self._finished else {"cancelled": 1}))

    def __enter__(self) -> Generation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Pipeline:
    """The stages, the database and the limits a request is checked with.

    `limits`: the gateway's request limits (scene size, motion length); None for a caller that
    trusts its input (the command line's generate, the evaluations): the output size is bounded
    all the same (gateway.validation.output_limit).
    """

    def __init__(self, stages: Stages, db: DatabaseView, settings: GatewaySettings, scenes: SceneStore,
                 limits: Limits | None = None) -> None:
        self.stages = stages
        self.db = db
        self.settings = settings
        self.scenes = scenes
        self.limits = limits
        self.counters = Counters()
        self.rigs = RigStore(getattr(settings, "rigs_dir", None))
        self.resume_cache = ResumeCache.from_settings(settings)  # finished results' checkpoints, for edits
        self._vocabulary: list[str] | None = None

    def start(
        self, request: GenerateRequest, plan: Plan | CastPlan | None = None, *, start: StartPose | None = None,
        exclude: list[BusyClip] | None = None, record: CharacterCheckpoints | None = None,
        retake: Retake | None = None, matched: Callable[[list[Pick]], None] | None = None,
    ) -> Generation:
        """Plan and open the pick stream; raises GatewayError / StageUnavailable before any output.

        `plan`: the plan `check` made for this request; without one the request is checked and
        planned here. `start`: the pose
        the character begins in (evaluation's seeded start poses); None: retrieval chooses.
        `exclude`: clips other characters of the story play, and when (gateway.pipeline.cast).
        `record`: a cast character's store for its checkpoints (not the edit cache); `retake`:
        go on from one of them at its segment (gateway.pipeline.cast_resume). `matched`: the
        walk is made to its end before the first frame and its picks handed to `matched` (a
        cast's next character walks avoiding them); the frames then stream as without it.
        A CastPlan (a story with several characters) gives a gateway.pipeline.cast.CastGeneration.
        """
        # the format registry imports the encoders, which import this module
        from gateway.formats import get_format

        started = time.perf_counter()
        if plan is None:
            plan = self.check(request).plan
        if isinstance(plan, CastPlan):  # several characters: each through this pipeline (gateway.pipeline.cast)
            from gateway.pipeline.cast import start_cast

            return start_cast(self, request, plan)  # type: ignore[return-value]
        retargeter = self.retargeter(request)
        prematched = get_format(request.format).prematched  # the file states its frame count first
        identity = result_identity(self, request, plan)
        # a character of a cast (exclude: clips the others play) is neither recorded nor resumed:
        # the content hash does not cover the others' clips
        solo = start is None and not exclude and record is None and retake is None
        resume: ResumeFrom | None
        if retake is not None:
            identity = replace(identity, changed_segment=retake.segment)
            resume = retake.resume
            record = retake.store
        else:
            resume = resume_point(self, request, identity.changed_segment) if solo else None
        recorder = recorder_for(self, request, identity.content_hash, prematched,
                                None if solo or record is not None else True, inherited(resume))
        if recorder is not None and record is not None:
            recorder.cache = record  # type: ignore[assignment]  # the character's own store
        extra: dict = {"exclude": exclude} if exclude else {}  # stand-in retrieval clients (tests) need not know it
        if resume is not None:
            extra["resume"] = resume.checkpoint.walk
        picks = self.stages.retrieval.match(plan, request.seed, start, **extra)
        if matched is not None:
            picks = walked_to_the_end(picks)
            matched(picks.picks)
        try:
            if identity.changed_segment is not None:  # an edit: read ahead to the first changed segment
                picks = EditPicks(picks, identity.changed_segment, self.settings.transition_frames)
            generation = Generation(self, request, plan, picks, started, prematch=prematched,
                                    retargeter=retargeter, identity=identity, resume=resume, recorder=recorder)
        except BaseException:
            picks.close()
            raise
        self.counters.add(active=1, started=1)
        return generation

    def check(self, request: GenerateRequest, prefix: str = "", stream: bool | None = None) -> Checked:
        """Check and plan `request` with this pipeline's limits (gateway.validation.check_request)."""
        return check_request(self, request, self.limits, prefix, stream)

    def retargeter(self, request: GenerateRequest) -> Retargeter | None:
        """The retargeter onto the request's rig (None: none asked); NotFound / 422 naming the field."""
        if getattr(request, "rig", None) is None:
            return None
        if self.db.rig is None:
            raise GatewayError("this gateway's database has no rig to retarget from", field="rig", status=422,
                               type="invalid_rig")
        return self.rigs.retargeter(request.rig, self.db.rig, self.db.rest_foot_heights_m)

    def vocabulary(self) -> list[str]:
        if self._vocabulary is None:
            self._vocabulary = self.stages.retrieval.vocabulary()
        return self._vocabulary
