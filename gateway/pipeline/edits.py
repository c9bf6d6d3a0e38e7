"""Edit and regenerate: content hashes of results, and where an edited plan's frames start to differ.

Every result carries `content_hash`: sha-256 of what decides its frames (the input plan or
the story, the scene, seed, fps, blend method, transition length, rig, the database version,
the blender's model version and retrieval's: artifacts, matching configuration, text encoder).
A request naming a `previous` result sends its plan, seed and hash; the gateway recomputes the
hash on this server, and a mismatch (another database or model, other settings, an altered
plan) is a 409 before anything runs.

Generation is causal: the scheduler lays segments out in order, retrieval walks them in order
with one seeded generator, and the blender's frame k depends only on clips up to the one that
plays at k (its transition into a new segment takes at most `transition_frames` frames of the
segment before, the foot lock looks FOOT_LOCK_LOOKAHEAD frames ahead). So when an edited plan's
timed segments equal the previous plan's up to segment k, every frame before
N = first frame of segment k - transition_frames - lookahead is the previous result's, bit for
bit. The edit goes on from the stages' checkpoints at segment k when the previous result's are
kept (gateway.pipeline.resume), else recomputes the prefix; either way only frames from N on
are encoded and sent.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from gateway.errors import GatewayError
from motioncore import CANONICAL_FPS
from proto.v1.frames import FrameChunk
from proto.v1.gateway import GenerateRequest
from proto.v1.plan import Plan, Scene
from proto.v1.plan_input import PlanInput
from proto.v1.retrieval import Pick

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline

# Frames after a frame that the blender's foot lock reads (services.blender.domain.foot_lock
# LOOKAHEAD_FRAMES is 1), with one frame to spare; the gateway does not import the blender.
FOOT_LOCK_LOOKAHEAD = 2


def model_version(pipeline: Pipeline) -> str:
    """The models that decide frames as one short digest: the blender's checkpoint (its size,
    config and database; 'none' without one) and retrieval's model version."""
    cached = getattr(pipeline, "_model_version", None)
    if cached is not None:
        return cached
    retrieval = getattr(pipeline.stages.retrieval, "model_version", None)
    digest = f"{_blender_version(pipeline)}.{(retrieval() if callable(retrieval) else None) or 'none'}"
    pipeline._model_version = digest  # type: ignore[attr-defined]
    return digest


def _blender_version(pipeline: Pipeline) -> str:
    blender = pipeline.stages.blender
    info: Any = getattr(getattr(blender, "blender", None), "checkpoint_info", None)
    if info:  # as JSON reads it, so the in-process dict and the HTTP answer hash alike
        info = json.loads(json.dumps(info, default=str))
    ask = getattr(blender, "info", None)  # HttpBlender: GET /v1/blend/info
    if info is None and callable(ask):
        info = (ask() or {}).get("checkpoint")
    keys = ("size_bytes", "db_version", "config", "parameters")
    return "none" if not info else hashlib.sha256(
        json.dumps({k: info.get(k) for k in keys}, sort_keys=True, default=str).encode()).hexdigest()[:16]


def content_hash(pipeline: Pipeline, request: GenerateRequest, scene: Scene, plan: PlanInput | None = None,
                 seed: int | None = None, timed: Plan | None = None) -> str:
    """sha-256 (hex) of what decides a result's frames on this server; `plan`/`seed` replace the
    request's. A story's hash also covers its timed plan `timed`: the frames follow from that
    plan, which an in-process caller (the evaluation's paper paths) may hand in itself."""
    plan = plan if plan is not None else request.plan
    story: dict[str, Any] = {"story": request.story, "backend": request.backend}
    if timed is not None:
        story["timed_plan"] = timed.model_dump(mode="json")
    what: dict[str, Any] = {
        "input": plan.model_dump(mode="json") if plan is not None else story,
        "scene": scene.model_dump(mode="json"),
        "seed": request.seed if seed is None else seed,
        "fps": float(request.fps),
        "blend_method": request.blend_method,
        "transition_frames": pipeline.settings.transition_frames,
        "rig": None if request.rig is None else request.rig.model_dump(mode="json"),
        "database": pipeline.db.version,
        "models": model_version(pipeline),
    }
    return hashlib.sha256(json.dumps(what, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def check_previous(pipeline: Pipeline, request: GenerateRequest, scene: Scene) -> None:
    """409 unless `request.previous` is a result of this server's database and models (and settings)."""
    prev = request.previous
    if prev is None:
        return
    expected = content_hash(pipeline, request, scene, prev.plan, prev.seed)
    if expected != prev.content_hash:
        raise GatewayError(
            f"previous.content_hash does not match previous.plan and previous.seed on this server (database "
            f"{pipeline.db.version}, models {model_version(pipeline)}, this request's scene, fps, blend method and "
            "rig): the previous result is stale (another database or model version) or was made with other "
            "settings; generate it again in full", field="previous.content_hash", status=409, type="stale_previous")


def first_change(previous: Plan, edited: Plan) -> int:
    """Index of the first timed segment that differs (len of the shorter when one extends the other)."""
    for k, (a, b) in enumerate(zip(previous.segments, edited.segments, strict=False)):
        if a != b and a.model_dump() != b.model_dump():  # equal models first: no dump of the whole prefix
            return k
    return min(len(previous.segments), len(edited.segments))


class EditPicks:
    """The pick stream of an edit: picks are read ahead up to the first pick of segment k, so
    the first frame that may differ (`from_native`, 30 fps) is known before any frame is made."""

    def __init__(self, source, changed: int, transition_frames: int) -> None:  # noqa: ANN001 - a PickStream
        self._source = source
        self._it = iter(source)
        self._ahead: list[Pick] = []
        start = None
        end = 0
        for pick in self._it:
            self._ahead.append(pick)
            if pick.segment_index >= changed:
                start = pick.output_start_frame
                break
            end = pick.output_start_frame + pick.nframes
        start = end if start is None else start  # the edit only removed segments at the end
        self.from_native = max(0, start - transition_frames - FOOT_LOCK_LOOKAHEAD)

    def __iter__(self) -> Iterator[Pick]:
        while self._ahead:
            yield self._ahead.pop(0)
        yield from self._it

    @property
    def walk_checkpoints(self) -> dict | None:
        """The source's (InProcessRetrieval: segment -> the walk at its start), if it records them."""
        return getattr(self._source, "walk_checkpoints", None)

    def close(self) -> None:
        close = getattr(self._source, "close", None)
        if close is not None:
            close()


def output_from_frame(from_native: int, fps: float) -> int:
    """The first output frame (at `fps`) that may read a native frame >= from_native (an
    output frame interpolates the two native frames around it)."""
    if from_native <= 0:
        return 0
    if fps == CANONICAL_FPS:
        return from_native
    return max(0, int((from_native - 1) * fps // CANONICAL_FPS))


@dataclass(frozen=True)
class ResultIdentity:
    """What a result says of itself: the plan input, its content hash, the edit's first changed segment."""

    input_plan: PlanInput | None = None
    content_hash: str | None = None
    changed_segment: int | None = None  # an edit: the first timed segment that differs from the previous plan


def result_identity(pipeline: Pipeline, request: GenerateRequest, plan: Plan) -> ResultIdentity:
    """The identity of the result `request` makes from its timed `plan` (an edit's: replans the previous plan)."""
    from gateway.validation import resolve_scene

    scene = resolve_scene(pipeline, request)
    input_plan = request.plan
    if input_plan is None:  # a story: its plan read as a plan input (proto.v1.plan_input's conversion)
        try:
            input_plan = PlanInput.model_validate(plan.model_dump(mode="json"))
        except ValueError:  # a segment the input cannot state (a caption over its length): none
            input_plan = None
    changed = None
    if request.previous is not None:
        from gateway.pipeline.resume import previous_timed_plan

        previous = previous_timed_plan(pipeline, request) or pipeline.stages.scheduler.plan_input(
            request.previous.plan, scene, pipeline.vocabulary())
        changed = first_change(previous, plan)
    timed = plan if request.plan is None else None  # a story's (or a handed-in) timed plan
    return ResultIdentity(input_plan, content_hash(pipeline, request, scene, timed=timed), changed)


def tail_of(chunk: FrameChunk, first: int) -> FrameChunk:
    """The frames of `chunk` from frame index `first` on (all of them when it starts later)."""
    skip = min(max(first - chunk.start_frame, 0), chunk.nframes)
    if skip == 0:
        return chunk
    return replace(
        chunk, start_frame=chunk.start_frame + skip, root_positions=chunk.root_positions[skip:],
        rotations=chunk.rotations[skip:], segment_ids=chunk.segment_ids[skip:],
        synthesized=None if chunk.synthesized is None else chunk.synthesized[skip:],
    )


__all__ = ["EditPicks", "ResultIdentity", "check_previous", "content_hash", "first_change", "model_version",
           "output_from_frame", "result_identity", "tail_of"]
