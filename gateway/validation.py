"""The one validation of a generation request: POST /v1/generate, WS /v1/stream, POST /v1/jobs, workers.

`check_request` does everything that can fail because of the request before any clip is
matched: story length and emptiness, the scene (by name or inline, its size), the blend
method, the plan itself (the scheduler checks the scene's geometry and the story), the motion
length and the size of the output, the rig to retarget to. A direct generation runs it in
Pipeline.check, with the limits the pipeline was built with (gateway.security.budget calls it
once per request, under the request's one deadline); a job's worker runs it
before the job's generation, so a story that cannot be planned is a failed job whose error has
the same type, message and field as the direct generation's 4xx.

`check_submission` is the part that costs no planning and reads no file: what POST /v1/jobs
checks on every story before anything is recorded (a 4xx, its field prefixed `request.story`,
`batch[3].story`). Planning (tens of ms of CPU a story) and inline rigs are left to the
workers, so a key's batches cost the gateway next to nothing and the key's planning is
bounded by its share of the workers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from gateway.errors import GatewayError, NotFound
from gateway.pipeline.framing import frame_count
from gateway.security.limits import Limits, check_plan, check_scene
from motioncore import CANONICAL_FPS
from proto.v1.cast import CastPlan
from proto.v1.gateway import GenerateRequest
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Plan, Scene

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline
    from motioncore.retarget import Retargeter


@dataclass(frozen=True)
class Checked:
    """A request that passed every check: its scene and its plan."""

    scene: Scene
    plan: Plan | CastPlan  # a CastPlan: a story with several characters
    njoints: int | None = None  # the output skeleton's joints (the request's rig's); None: the database's


def _prefixed(exc: GatewayError, prefix: str) -> GatewayError:
    if prefix:
        exc.field = f"{prefix}{exc.field}" if exc.field else prefix.rstrip(".")
    return exc


def check_request(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None = None,
                  prefix: str = "", stream: bool | None = None) -> Checked:
    """Check and plan `request`; raises GatewayError (field prefixed by `prefix`) or StageUnavailable.
    stream: whether the result is sent as a stream (no output total); None: by its format."""
    try:
        return _check(pipeline, request, limits, is_stream(request) if stream is None else stream)
    except GatewayError as exc:
        if exc.status < 500:
            _prefixed(exc, prefix)
        raise


def check_submission(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None = None,
                     prefix: str = "") -> Scene:
    """The checks of `check_request` that need no plan and no file parsed (microseconds a story,
    bar the blender's cached list of methods): story length and emptiness, the scene by name or
    its size inline, the blend method, a named rig. Raises GatewayError, its field prefixed."""
    try:
        return _check_cheap(pipeline, request, limits)
    except GatewayError as exc:
        if exc.status < 500:
            _prefixed(exc, prefix)
        raise


def resolve_scene(pipeline: Pipeline, request: GenerateRequest) -> Scene:
    if request.scene is not None:
        return request.scene
    if request.scene_name is None:  # a story without a scene happens on the open floor
        return open_floor_scene()
    try:
        return pipeline.scenes.get(request.scene_name)
    except KeyError:
        raise NotFound(
            f"no scene named {request.scene_name!r}; known scenes: {', '.join(pipeline.scenes.names()) or 'none'}",
            field="scene_name",
        ) from None


def blender_methods(pipeline: Pipeline) -> list[str] | None:
    """The blender's methods, when its client can list them (the fakes of some tests cannot)."""
    lister = getattr(pipeline.stages.blender, "methods", None)
    return lister() if callable(lister) else None


def default_blend_method(pipeline: Pipeline) -> str:
    """pmt when the blender has its trained model, else inertialization (a skeleton without a
    model yet: `storymotion generate` and the evaluations then use the classical blend)."""
    return "pmt" if "pmt" in (blender_methods(pipeline) or []) else "inertialization"


def check_blend_method(pipeline: Pipeline, method: str) -> None:
    methods = blender_methods(pipeline)
    if methods and method not in methods:
        raise GatewayError(f"unknown blend method {method!r}; this blender offers {', '.join(methods)}",
                           field="blend_method", status=422, type="unknown_blend_method")


DEFAULT_MAX_MOTION_S = 600.0  # SecuritySettings.max_motion_s's default, for a pipeline without limits


def output_limit(pipeline: Pipeline, limits: Limits | None = None) -> int:
    """Joint-frames one body result may hold: GatewaySettings.max_output_joint_frames, or (None)
    the longest motion the limits allow at 30 fps on the database's skeleton."""
    explicit = getattr(pipeline.settings, "max_output_joint_frames", None)
    if explicit is not None:
        return int(explicit)
    motion_s = limits.max_motion_s if limits is not None else DEFAULT_MAX_MOTION_S
    return frame_count(motion_s, CANONICAL_FPS) * pipeline.db.skeleton.njoints


def is_stream(request: GenerateRequest) -> bool:
    """Whether the request's format is a stream (no per-request total; gateway.formats)."""
    from gateway.formats import get_format  # the registry imports the encoders, which import the pipeline

    return get_format(request.format).stream


def check_output_size(pipeline: Pipeline, plan: Plan | CastPlan, fps: float, njoints: int | None = None,
                      limits: Limits | None = None) -> None:
    """Frames x joints of a body result, bounded per request (output_limit); njoints: the output
    skeleton's (a rig's), default the database's."""
    limit = output_limit(pipeline, limits)
    nframes = frame_count(plan.duration_s, fps)
    njoints = njoints or pipeline.db.skeleton.njoints
    if nframes * njoints > limit:
        at_native = frame_count(plan.duration_s, CANONICAL_FPS) * njoints
        field = "fps" if at_native <= limit and fps > CANONICAL_FPS else "story"
        raise GatewayError(
            f"the result would hold {nframes} frames x {njoints} joints = {nframes * njoints:,} joint-frames "
            f"({plan.duration_s:.1f} s at {fps:g} fps); the limit per request is {limit:,} "
            "(ask for a lower fps or split the story)", field=field, status=413, type="output_too_large")


def check_rig_name(pipeline: Pipeline, request: GenerateRequest) -> None:
    """A rig named by the request is one of the server's (404 rig.name); an inline one is read
    with the plan (check_request)."""
    rig = getattr(request, "rig", None)
    if rig is None:
        return
    if getattr(pipeline.db, "rig", None) is None:
        pipeline.retargeter(request)  # the 422 saying the database has no rig to retarget from
    store = getattr(pipeline, "rigs", None)
    if rig.name is None or store is None:
        return
    names = store.names()
    if rig.name not in names:
        raise NotFound(f"no rig named {rig.name!r}; known rigs: {', '.join(names) or 'none'}", field="rig.name")


def _check_cheap(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None) -> Scene:
    settings = pipeline.settings
    if request.plan is not None:  # a plan as input (proto.v1.plan_input): no story to check
        return _check_plan_cheap(pipeline, request, limits)
    assert request.story is not None  # GenerateRequest's validator: a story or a plan
    if len(request.story) > settings.max_story_chars:
        raise GatewayError(f"story is {len(request.story)} characters; the limit is {settings.max_story_chars}",
                           field="story", status=413, type="story_too_long")
    if not request.story.strip():
        raise GatewayError("story is empty", field="story", status=422, type="empty_story")
    scene = resolve_scene(pipeline, request)
    if limits is not None and request.scene is not None:
        check_scene(scene, limits)
    check_blend_method(pipeline, request.blend_method)
    check_rig_name(pipeline, request)
    return scene


def _check(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None, stream: bool) -> Checked:
    scene = _check_cheap(pipeline, request, limits)
    retargeter = pipeline.retargeter(request) if getattr(request, "rig", None) is not None else None
    if request.plan is not None:
        return _checked_plan(pipeline, request, limits, scene, _plan_input(pipeline, request, scene), retargeter,
                             stream)
    assert request.story is not None
    vocabulary = pipeline.vocabulary()  # the captions: the LLM's choices, the rules' open vocabulary
    scheduler = pipeline.stages.scheduler
    planner = getattr(scheduler, "plan_story", None) or scheduler.plan  # stand-in schedulers (tests): one character
    plan = planner(request.story, scene, request.backend, vocabulary)
    if isinstance(plan, CastPlan):  # several characters (gateway.pipeline.cast)
        return _checked_cast(pipeline, request, limits, scene, plan, retargeter, stream)
    if not plan.segments:
        raise GatewayError("the story gives the character nothing to do", field="story", status=422,
                           type="empty_plan")
    return _checked_plan(pipeline, request, limits, scene, plan, retargeter, stream)


def _check_plan_cheap(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None) -> Scene:
    """A plan input's checks that need no planning: the scene, blend method, rig name, and an
    edit's format and content hash (409 for a stale previous result)."""
    from gateway.formats import get_format
    from gateway.pipeline.edits import check_previous

    scene = resolve_scene(pipeline, request)
    if limits is not None and request.scene is not None:
        check_scene(scene, limits)
    check_blend_method(pipeline, request.blend_method)
    check_rig_name(pipeline, request)
    if request.previous is not None:
        if get_format(request.format).file:  # a BVH / GLB file is whole: an edit's tail is not one
            raise GatewayError(f"an edit (previous) streams the changed frames; format {request.format!r} is a "
                               "whole file: use ndjson, sse, binary, json or the WebSocket", field="format",
                               status=422, type="invalid_format")
        check_previous(pipeline, request, scene)
    return scene


def _plan_input(pipeline: Pipeline, request: GenerateRequest, scene: Scene) -> Plan:
    """The timed plan of a plan input (and, for an edit, a check that the previous plan still plans)."""
    from gateway.pipeline.resume import previous_timed_plan

    assert request.plan is not None
    vocabulary = pipeline.vocabulary()
    plan = pipeline.stages.scheduler.plan_input(request.plan, scene, vocabulary)
    if request.previous is not None and previous_timed_plan(pipeline, request) is None:
        try:
            pipeline.stages.scheduler.plan_input(request.previous.plan, scene, vocabulary)
        except GatewayError as exc:
            if exc.field and exc.field.startswith("plan"):
                exc.field = "previous." + exc.field
            raise
    return plan


def _checked_cast(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None, scene: Scene,
                  cast: CastPlan, retargeter: Retargeter | None, stream: bool) -> Checked:
    """A story with several characters: each character's plan checked as one story's, and the
    output size over all of them; the format must hold several skeletons."""
    from gateway.pipeline.cast import check_cast_format

    if request.previous is not None:
        raise GatewayError("`previous` edits a one-character result; a story with several characters is "
                           "generated whole", field="previous", status=422, type="validation_error")
    if not stream:
        check_cast_format(request.format)
    njoints = retargeter.target.skeleton.njoints if retargeter is not None else None
    for member in cast.characters:
        if not member.plan.segments:
            raise GatewayError(f"the story gives {member.name} nothing to do", field="story", status=422,
                               type="empty_plan")
        if limits is not None:
            check_plan(member.plan, limits)
    if not stream:
        total = sum(m.plan.duration_s for m in cast.characters)
        check_output_size(pipeline, cast.model_copy(update={"duration_s": total}), float(request.fps), njoints,
                          limits)
    return Checked(scene=scene, plan=cast, njoints=njoints)


def _checked_plan(pipeline: Pipeline, request: GenerateRequest, limits: Limits | None, scene: Scene, plan: Plan,
                  retargeter: Retargeter | None, stream: bool) -> Checked:
    njoints = retargeter.target.skeleton.njoints if retargeter is not None else None
    try:
        if limits is not None:
            check_plan(plan, limits)
        if not stream:
            check_output_size(pipeline, plan, float(request.fps), njoints, limits)
    except GatewayError as exc:
        if request.plan is not None and exc.field == "story":  # the motion's length is the plan's doing
            exc.field = "plan"
        raise
    return Checked(scene=scene, plan=plan, njoints=njoints)
