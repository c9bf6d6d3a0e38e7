"""Resume an edit at its first changed segment instead of recomputing the prefix.

A streamed generation records a checkpoint when the blender asks for the first pick of each
segment: everything the rest of the stream depends on besides the plan from there on —
retrieval's walk (state and the seeded generator's position, recorded by the walker when it
started the segment), the blender's stream (transition context, the open clip's tail, the two
feet's lock state and the frames the lock holds back), and the gateway's own (frame assembler,
metrics so far, picks made, the last output frames). At that moment every stage waits for its
next input, so the state is whole. The checkpoints of a finished result are kept under its
content hash in a bounded in-memory cache (results LRU, a byte bound per result that thins
its checkpoints, a TTL).

An edit of a result in the cache resumes the stages at the last checkpoint at or before its
first changed segment (the segments before it are the same, so the stages stood exactly there)
and replays from the checkpoint's last output frames those at or after `from_frame`; the tail
is then the frames a full run of the edited plan makes, bit for bit, and the prefix is never
recomputed. A result not in the cache (another server, evicted, a BVH file, the HTTP stages,
which keep their state in their own processes) is recomputed from the start as before.
"""

from __future__ import annotations

import copy
import threading
import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gateway.pipeline.edits import FOOT_LOCK_LOOKAHEAD, output_from_frame
from motioncore import CANONICAL_FPS
from proto.v1.frames import FrameChunk
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick

if TYPE_CHECKING:
    from gateway.metrics import MetricsAccumulator
    from gateway.pipeline.framing import FrameAssembler
    from gateway.pipeline.orchestrator import Generation, Pipeline
    from proto.v1.gateway import GenerateRequest


@dataclass(frozen=True)
class Checkpoint:
    """A generation as it stands when the blender asks for the first pick of `segment`."""

    segment: int
    walk: object  # retrieval's walk at the segment's start (services.retrieval WalkCheckpoint)
    blend: object  # the blender's stream state (services.blender BlendRun.snapshot())
    assembler: FrameAssembler
    metrics: MetricsAccumulator
    pending: tuple[Pick, ...]  # picks handed to the blender, not yet reported
    npicks: int  # picks handed to the blender so far (a prefix of the result's picks)
    synthesized: int
    recent: tuple[FrameChunk, ...]  # the last output chunks, whole (the frames an edit may replay)
    nbytes: int = 0

    @property
    def emitted(self) -> int:
        return self.assembler.emitted

    def covers(self, from_frame: int) -> bool:
        """True when the frames from `from_frame` on are this checkpoint's to replay or to make."""
        first = self.recent[0].start_frame if self.recent else self.emitted
        return first <= from_frame or self.emitted <= from_frame


@dataclass
class ResultCheckpoints:
    """A finished result's checkpoints (by segment), its timed plan and its picks."""

    content_hash: str
    timed_plan: Plan
    picks: list[Pick]
    checkpoints: dict[int, Checkpoint]
    created: float = field(default_factory=time.monotonic)

    @property
    def nbytes(self) -> int:
        return sum(c.nbytes for c in self.checkpoints.values())

    def restart_frame(self, segment: int, transition_frames: int, fps: float) -> int:
        """The output frame an edit whose first changed segment is `segment` starts at
        (edits.EditPicks computes the same from the edited plan's picks: the picks before the
        segment are this result's)."""
        start = None
        for pick in self.picks:
            if pick.segment_index >= segment:
                start = pick.output_start_frame
                break
        if start is None:
            last = self.picks[-1] if self.picks else None
            start = 0 if last is None else last.output_start_frame + last.clip.nframes
        return output_from_frame(max(0, start - transition_frames - FOOT_LOCK_LOOKAHEAD), fps)

    def resume_point(self, segment: int, from_frame: int) -> Checkpoint | None:
        """The last checkpoint at or before `segment` that can make every frame from `from_frame` on."""
        best = None
        for k, cp in self.checkpoints.items():
            if k <= segment and cp.covers(from_frame) and (best is None or k > best.segment):
                best = cp
        return best


class ResumeCache:
    """Finished results' checkpoints by content hash: at most `max_results` (least recently used
    out first), each thinned to at most `max_result_bytes`, for `ttl_s` seconds."""

    def __init__(self, max_results: int = 16, max_result_bytes: int = 64 << 20, ttl_s: float = 1800.0) -> None:
        self.max_results = max_results
        self.max_result_bytes = max_result_bytes
        self.ttl_s = ttl_s
        self._entries: OrderedDict[str, ResultCheckpoints] = OrderedDict()
        self._lock = threading.Lock()

    @classmethod
    def from_settings(cls, settings) -> ResumeCache:  # noqa: ANN001 - GatewaySettings
        return cls(int(getattr(settings, "edit_checkpoint_results", 16)),
                   int(getattr(settings, "edit_checkpoint_mb", 64)) << 20,
                   float(getattr(settings, "edit_checkpoint_ttl_s", 1800.0)))

    def get(self, content_hash: str) -> ResultCheckpoints | None:
        with self._lock:
            entry = self._entries.get(content_hash)
            if entry is None:
                return None
            if time.monotonic() - entry.created > self.ttl_s:
                del self._entries[content_hash]
                return None
            self._entries.move_to_end(content_hash)
            return entry

    def put(self, entry: ResultCheckpoints) -> None:
        if self.max_results <= 0:
            return
        thin(entry, self.max_result_bytes)
        if not entry.checkpoints:
            return
        with self._lock:
            self._entries[entry.content_hash] = entry
            self._entries.move_to_end(entry.content_hash)
            while len(self._entries) > self.max_results:
                self._entries.popitem(last=False)

    def __len__(self) -> int:
        return len(self._entries)


def thin(entry: ResultCheckpoints, max_bytes: int) -> None:
    """Drop every other checkpoint (the first kept) until the entry fits in max_bytes: an edit
    then resumes up to one more segment back."""
    while entry.checkpoints and entry.nbytes > max_bytes:
        keys = sorted(entry.checkpoints)
        if len(keys) == 1:
            entry.checkpoints.clear()
            return
        entry.checkpoints = {k: entry.checkpoints[k] for k in keys[::2]}


def _nbytes(*objs: object) -> int:
    """Bytes of the numpy arrays in objs (and their attributes, lists and tuples), roughly."""
    total, seen, stack = 0, set(), list(objs)
    while stack:
        obj = stack.pop()
        if id(obj) in seen or obj is None or isinstance(obj, (int, float, str, bool)):
            continue
        seen.add(id(obj))
        if isinstance(obj, np.ndarray):
            total += obj.nbytes
        elif isinstance(obj, (list, tuple, deque)):
            stack.extend(obj)
        elif isinstance(obj, dict):
            stack.extend(obj.values())
        elif hasattr(obj, "__dict__"):
            stack.extend(vars(obj).values())
    return total


def _metrics_copy(metrics: MetricsAccumulator) -> MetricsAccumulator:
    """An accumulator that goes on from where `metrics` is (its per-chunk arrays are shared, never written)."""
    other = copy.copy(metrics)
    other._kept = list(metrics._kept)
    other._roots = list(metrics._roots)
    other._measured = None
    return other


class Recorder:
    """Checkpoints of one streamed generation, and what it last sent (kept `keep_frames` deep)."""

    def __init__(self, cache: ResumeCache, content_hash: str, keep_frames: int,
                 inherited: dict[int, Checkpoint] | None = None) -> None:
        self.cache = cache
        self.content_hash = content_hash
        self.keep_frames = keep_frames
        self.checkpoints: dict[int, Checkpoint] = dict(inherited or {})
        self.recent: deque[FrameChunk] = deque()
        self._recent_frames = 0
        self._last_segment: int | None = None

    def output(self, chunk: FrameChunk) -> None:
        """An output chunk as the assembler made it (before an edit drops the kept prefix)."""
        self.recent.append(chunk)
        self._recent_frames += chunk.nframes
        while self.recent and self._recent_frames - self.recent[0].nframes >= self.keep_frames:
            self._recent_frames -= self.recent.popleft().nframes

    def before_pick(self, generation: Generation, pick: Pick) -> None:
        """Called before each pick goes to the blender: a checkpoint when it starts a segment."""
        k = pick.segment_index
        if k == self._last_segment:
            return
        self._last_segment = k
        walks = getattr(generation._picks, "walk_checkpoints", None) or {}
        walk = walks.get(k)
        snapshot = getattr(generation._frames_in, "snapshot", None)
        if walk is None or snapshot is None:
            return
        blend = snapshot()
        if blend is None:
            return
        recent = tuple(self.recent)
        assembler = copy.copy(generation._assembler)
        self.checkpoints[k] = Checkpoint(
            segment=k, walk=walk, blend=blend, assembler=assembler, metrics=_metrics_copy(generation._metrics),
            pending=tuple(generation._pending), npicks=len(generation._picks_seen),
            synthesized=generation._synthesized, recent=recent,
            nbytes=_nbytes(blend, assembler, recent) + 512,
        )

    def commit(self, generation: Generation) -> None:
        """The generation finished: its checkpoints go into the cache under its content hash."""
        self.cache.put(ResultCheckpoints(self.content_hash, generation.planned, list(generation._picks_seen),
                                         self.checkpoints))


def recorder_for(pipeline: Pipeline, request: GenerateRequest, content_hash: str | None, prematched: bool,
                 start: object, inherited: dict[int, Checkpoint] | None = None) -> Recorder | None:
    """A recorder when the generation can be resumed later: in-process stages, streamed (a file
    format's state differs: its length is fixed first), from retrieval's own start pose (the
    content hash does not cover a start pose handed in) and with a content hash."""
    if content_hash is None or prematched or start is not None or not resumable(pipeline):
        return None
    tf = pipeline.settings.transition_frames
    # an edit may replay the frames from (its segment's start - transition - lookahead) up to
    # where the checkpoint's output stood (held back by the foot lock, up to ~15 frames)
    keep = int(np.ceil((2 * (tf + FOOT_LOCK_LOOKAHEAD) + 32) * float(request.fps) / CANONICAL_FPS)) + 2
    return Recorder(pipeline.resume_cache, content_hash, keep, inherited)


def resumable(pipeline: Pipeline) -> bool:
    stages = pipeline.stages
    return bool(getattr(stages.retrieval, "resumable", False) and getattr(stages.blender, "resumable", False))


@dataclass(frozen=True)
class ResumeFrom:
    """Where an edit resumes: the previous result's checkpoints and the one to go on from."""

    entry: ResultCheckpoints
    checkpoint: Checkpoint
    from_frame: int  # output frames, the edit's first frame that may differ


def resume_point(pipeline: Pipeline, request: GenerateRequest, changed: int | None) -> ResumeFrom | None:
    """The checkpoint an edit resumes from, or None (not an edit, not in the cache, not resumable)."""
    if changed is None or request.previous is None or not resumable(pipeline):
        return None
    entry = pipeline.resume_cache.get(request.previous.content_hash)
    if entry is None:
        return None
    from_frame = entry.restart_frame(changed, pipeline.settings.transition_frames, float(request.fps))
    checkpoint = entry.resume_point(changed, from_frame)
    return None if checkpoint is None else ResumeFrom(entry, checkpoint, from_frame)


def previous_timed_plan(pipeline: Pipeline, request: GenerateRequest) -> Plan | None:
    """The timed plan of an edit's previous result when its checkpoints are kept (no need to
    plan it again: the content hash matched, so it plans to this on this server)."""
    cache = getattr(pipeline, "resume_cache", None)
    if request.previous is None or cache is None:
        return None
    entry = cache.get(request.previous.content_hash)
    return None if entry is None else entry.timed_plan


def restore(generation: Generation, resume: ResumeFrom) -> list[FrameChunk]:
    """Put the generation where the checkpoint stood; the output chunks to replay first."""
    cp = resume.checkpoint
    generation._assembler = copy.copy(cp.assembler)
    metrics = _metrics_copy(cp.metrics)
    metrics.plan = generation.plan
    generation._metrics = metrics
    generation._pending = deque(cp.pending)
    generation._picks_seen = list(resume.entry.picks[: cp.npicks])
    generation._synthesized = cp.synthesized
    recorder = generation._recorder
    if recorder is not None:
        for chunk in cp.recent:
            recorder.output(chunk)
    return [c for c in cp.recent if c.start_frame + c.nframes > resume.from_frame]


def inherited(resume: ResumeFrom | None) -> dict[int, Checkpoint] | None:
    """The previous result's checkpoints before the one an edit resumes from (its own prefix)."""
    if resume is None:
        return None
    return {k: c for k, c in resume.entry.checkpoints.items() if k < resume.checkpoint.segment}


__all__ = ["Checkpoint", "Recorder", "ResultCheckpoints", "ResumeCache", "ResumeFrom", "inherited",
           "previous_timed_plan", "recorder_for", "restore", "resumable", "resume_point"]
