"""Gateway wire messages: the public request and the messages of a generation stream.

Conventions (motioncore): metres, Y up, right-handed, ground (x, z); quaternions (w, x, y, z),
local to the parent joint; time in seconds from the start of the animation; frame k of a
stream at `fps` is at t = k / fps.

A stream (NDJSON lines, SSE events, WebSocket text messages) is, in order:
    one PlanMessage, then PickMessage and FramesMessage interleaved (a segment's pick comes
    before its first frames), then one DoneMessage; or an ErrorMessage, after which nothing.
Stable contract (v1): fields may be added with defaults, never renamed or removed.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from motioncore import CANONICAL_FPS
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastPlan
from proto.v1.common import ErrorBody, SkeletonMessage
from proto.v1.plan import Plan, Scene
from proto.v1.plan_input import PlanInput, PreviousResult
from proto.v1.registered_names import OneOfNames
from proto.v1.retrieval import Pick
from proto.v1.rig import RigSpec

# Media type of each output format (declared in the OpenAPI of POST /v1/generate): the v1
# formats; gateway/formats.py adds the formats it registers beyond these (`add_output_format`).
MEDIA_TYPES: dict[str, str] = {
    "ndjson": "application/x-ndjson",
    "sse": "text/event-stream",
    "bvh": "application/x-bvh",
    "binary": "application/octet-stream",
    "json": "application/json",
    "glb": "model/gltf-binary",
}
# The formats a batch job can store (proto.v1.jobs): the one JSON result and the files.
JOB_RESULT_FORMATS: list[str] = ["json", "bvh", "glb"]

# A name of MEDIA_TYPES (read when validating, so registered formats are accepted too).
OutputFormat = Annotated[str, OneOfNames(MEDIA_TYPES)]
JobResultFormat = Annotated[str, OneOfNames(JOB_RESULT_FORMATS)]


def add_output_format(name: str, media_type: str, *, job_result: bool = False) -> None:
    """Accept `name` as an output format (and as a job's stored format with job_result)."""
    MEDIA_TYPES[name] = media_type
    if job_result and name not in JOB_RESULT_FORMATS:
        JOB_RESULT_FORMATS.append(name)


def remove_output_format(name: str) -> None:
    """Undo add_output_format (tests that register a toy format)."""
    MEDIA_TYPES.pop(name, None)
    if name in JOB_RESULT_FORMATS:
        JOB_RESULT_FORMATS.remove(name)


class GenerateRequest(BaseModel):
    """Body of POST /v1/generate and the first message of WS /v1/stream."""

    model_config = ConfigDict(extra="forbid")

    plan: PlanInput | None = Field(
        default=None,
        description="A plan instead of a story (proto.v1.plan_input: segments with places or [x, z] targets, "
        "durations, styles); a timed Plan (`storymotion plan --json`, any result's `plan`) is read as one too.",
    )
    story: str | None = Field(
        default=None, min_length=1, validate_default=True,
        description="The story, plain English text (size limit: settings.max_story_chars); or null and give `plan`.",
    )
    previous: PreviousResult | None = Field(
        default=None,
        description="Edit a previous result: generation restarts at the first segment `plan` changes; the "
        "frames before `from_frame` (done / result) are the previous result's, bit for bit, and are not sent.",
    )
    scene: Scene | None = Field(
        default=None, description="The scene, inline; or null and give `scene_name`; neither: the open floor "
        "(proto.v1.open_floor: 100 m x 100 m, no obstacles, start at the origin (0, 0) facing +Z).",
    )
    scene_name: str | None = Field(
        default=None, min_length=1, max_length=64, description="Name of a scene the server holds (GET /v1/scenes; "
        "'open-floor' is always one)."
    )
    # strict: a seed of "7" or 7.0 is a client bug worth a 422, not a silent coercion
    seed: int = Field(
        default=0,
        ge=0,
        le=2**31 - 1,
        strict=True,
        description="Random seed of the clip choice; same seed, same output.",
    )
    fps: float = Field(
        default=CANONICAL_FPS,
        ge=1.0,
        le=240.0,
        strict=True,
        description="Output frame rate, frames/second (30 native; others resampled); a JSON number.",
    )
    blend_method: str = Field(
        default="pmt",
        min_length=1,
        max_length=64,
        description="Transition method of the blender, e.g. 'pmt', 'inertialization'.",
    )
    backend: Literal["rules", "llm"] = Field(default="rules", description="Story parser of the scheduler.")
    format: OutputFormat = Field(
        default="ndjson", description="Output format of POST /v1/generate (ignored on the WebSocket)."
    )
    rig: RigSpec | None = Field(
        default=None, description="Retarget the motion to this rig (by name, or inline BVH / GLB); null: the "
        "database skeleton. Every format then carries the rig's skeleton and rotations.",
    )

    @field_validator("story")
    @classmethod
    def _story_unless_plan(cls, story: str | None, info: ValidationInfo) -> str | None:
        # `plan` is declared first, so a missing story is an error on `story`, as before plans
        if story is None and "plan" in info.data and info.data["plan"] is None:
            raise ValueError("Field required: give `story` (or `plan`)")
        return story

    @model_validator(mode="after")
    def _story_or_plan(self) -> GenerateRequest:
        if (self.story is None) == (self.plan is None):
            raise ValueError("give exactly one of `story` and `plan`")
        if self.previous is not None and self.plan is None:
            raise ValueError("`previous` edits a plan: give the edited `plan`, not a story")
        return self

    @model_validator(mode="after")
    def _one_scene(self) -> GenerateRequest:
        # neither: the open floor (gateway.validation.resolve_scene)
        if self.scene is not None and self.scene_name is not None:
            raise ValueError("give only one of `scene` and `scene_name`")
        return self


class Frame(BaseModel):
    """One output frame as JSON."""

    frame: int = Field(ge=0, description="Frame index in the whole animation (at the stream's fps).")
    t: float = Field(ge=0, description="Time of the frame, seconds (= frame / fps).")
    root: list[float] = Field(description="Root (hip) world position [x, y, z], metres, Y up.")
    rotations: list[list[float]] = Field(
        description="Local rotation of every joint [w, x, y, z], (J, 4), skeleton order."
    )
    segment: int = Field(ge=0, description="Index of the plan segment this frame belongs to.")


class Metrics(BaseModel):
    """Quality of the whole result, measured on the native 30 fps frames."""

    trajectory_error_m: float = Field(
        description="Mean ground distance (x, z) between the plan position S(t) and the hip at t, metres."
    )
    foot_sliding_mps: float = Field(description="Mean horizontal speed of foot joints while in contact, metres/second.")
    physics_error_m: float = Field(
        description="Mean per frame of foot floating (lowest foot above its rest height while in contact) "
        "plus foot penetration (below the ground y = 0), metres."
    )


class SegmentTiming(BaseModel):
    """When a plan segment played in the generated motion (plan times are estimates that
    generation revises: a locomotion segment ends when the character has arrived)."""

    index: int = Field(ge=0, description="Plan segment index.")
    start_frame: int = Field(ge=0, description="First output frame of the segment, at the native 30 fps.")
    stop_frame: int = Field(ge=0, description="One past the segment's last output frame, at the native 30 fps.")
    start_s: float = Field(ge=0, description="Start time as generated, seconds.")
    end_s: float = Field(ge=0, description="End time as generated, seconds.")
    planned_start_s: float = Field(ge=0, description="Start time the plan estimated, seconds.")
    planned_end_s: float = Field(ge=0, description="End time the plan estimated, seconds.")
    arrived: bool | None = Field(
        default=None, description="Locomotion: the hip reached the place (within the arrival radius); null for actions."
    )
    arrival_error_m: float | None = Field(
        default=None, description="Locomotion: ground distance from the hip to the place at the segment's end, metres."
    )


class SourceClip(BaseModel):
    """A database clip the result uses, for attribution."""

    clip_id: int = Field(ge=0, description="Index into the motion database's clip table.")
    name: str = Field(description="Source file, relative to the dataset root.")
    dataset: str = Field(description="Dataset the clip comes from, e.g. 'bandai-1'.")
    segments: list[int] = Field(description="Plan segments that use frames of this clip.")
    licence: str | None = Field(
        default=None, description="Licence of the clip's dataset, e.g. 'Attribution-NonCommercial 4.0'."
    )


class PlanMessage(BaseModel):
    type: Literal["plan"] = Field(default="plan", description="Message kind.")
    plan: Plan = Field(description="The schedule the motion follows.")
    skeleton: SkeletonMessage = Field(description="The skeleton the frames animate.")
    nframes: int = Field(
        ge=1,
        description="Number of frames the stream will carry (at `fps`): exact when `timing` is 'generated', "
        "the plan's estimate when 'planned' (the done message then gives the count and the segment times).",
    )
    fps: float = Field(gt=0, description="Frame rate of the stream, frames/second.")
    timing: Literal["planned", "generated"] = Field(
        default="generated",
        description="'generated': the plan's segment times are those of the motion (every clip was picked "
        "first); 'planned': the scheduler's estimates, revised in the done message (a locomotion segment "
        "lasts until the character arrives).",
    )
    from_frame: int = Field(
        default=0, ge=0, description="First frame the stream carries: 0, or for an edit (`previous`) the first "
        "frame that may differ from the previous result's.",
    )
    character: str | None = Field(
        default=None, exclude_if=lambda v: v is None,
        description="A story with several characters: whose message this is (a CastMember name); absent otherwise.")


class PickMessage(BaseModel):
    type: Literal["pick"] = Field(default="pick", description="Message kind.")
    pick: Pick = Field(description="Retrieval's report for one segment (clip, caption, similarity, warnings).")
    character: str | None = Field(
        default=None, exclude_if=lambda v: v is None,
        description="A story with several characters: whose message this is (a CastMember name); absent otherwise.")


class FramesMessage(BaseModel):
    type: Literal["frames"] = Field(default="frames", description="Message kind.")
    frames: list[Frame] = Field(description="Consecutive frames, in order.")
    character: str | None = Field(
        default=None, exclude_if=lambda v: v is None,
        description="A story with several characters: whose message this is (a CastMember name); absent otherwise.")


# A result's identity (the done message and the whole JSON result carry the same four fields).
ResultInputPlan = Annotated[PlanInput | None, Field(
    description="The plan input this result was generated from (for a story: its plan read as one); send it "
    "back as `plan` (or as `previous.plan` with `content_hash` to edit).")]
ResultContentHash = Annotated[str | None, Field(
    description="sha-256 (hex) of input plan + seed + generation settings + database and model versions: the "
    "same hash, the same frames.")]
ResultFromFrame = Annotated[int, Field(
    ge=0, description="First frame this result carries (at its fps): 0, or for an edit the first frame that may "
    "differ from the previous result's (every frame before it is the previous result's).")]
ResultChangedSegment = Annotated[int | None, Field(
    description="Edit: the first timed segment that differs from the previous plan's; null otherwise.")]


class DoneMessage(BaseModel):
    type: Literal["done"] = Field(default="done", description="Message kind.")
    metrics: Metrics = Field(description="Quality metrics of the whole result.")
    sources: list[SourceClip] = Field(description="Database clips used, in order of first use.")
    attribution: str = Field(description="Licence and attribution text of the motion data.")
    nframes: int | None = Field(default=None, description="Frames the stream carried (at its fps).")
    plan: Plan | None = Field(default=None, description="The plan with every segment's times as generated.")
    timeline: list[SegmentTiming] = Field(
        default_factory=list, description="Every segment's times as generated (native 30 fps frames)."
    )
    synthesized_frames: int = Field(
        default=0, description="Native frames generated by the blender (transitions), not captured."
    )
    synthesized_share: float = Field(default=0.0, description="synthesized_frames / all native frames, [0, 1].")
    input_plan: ResultInputPlan = None
    content_hash: ResultContentHash = None
    from_frame: ResultFromFrame = 0
    changed_segment: ResultChangedSegment = None
    character: str | None = Field(
        default=None, exclude_if=lambda v: v is None,
        description="A story with several characters: whose message this is (a CastMember name); absent otherwise.")


class ErrorMessage(BaseModel):
    type: Literal["error"] = Field(default="error", description="Message kind.")
    error: ErrorBody = Field(description="What went wrong (same body as the HTTP error envelope).")
    character: str | None = Field(
        default=None, exclude_if=lambda v: v is None,
        description="A story with several characters: whose message this is (a CastMember name); absent otherwise.")


class CastSpacing(BaseModel):
    """How close the characters of a story came to each other, over every output frame."""

    min_hip_separation_m: float = Field(
        default=MIN_HIP_SEPARATION_M, description="The least ground distance two hips must keep, metres.")
    min_hip_distance_m: float | None = Field(
        description="The smallest ground distance between two characters' hips at any frame, metres.")
    close_frames: int = Field(ge=0, description="Frames where some pair of hips is closer than min_hip_separation_m.")
    closest_pair: list[str] | None = Field(default=None, description="The two characters that came closest.")


class CastMessage(BaseModel):
    """First message of a story with several characters: who is in it and how the cast was kept
    apart; then each character's PlanMessage, PickMessage, FramesMessage and DoneMessage carry
    `character` (frames of the same times in turn, character by character). When the frames go
    out as they are final, before the checks between the characters end (`final` false: no
    spacing yet), a second CastMessage with `final` true comes before the done messages."""

    type: Literal["cast"] = Field(default="cast", description="Message kind.")
    final: bool = Field(
        default=True, description="True: spacing, regenerations and warnings are the generated cast's; false: "
        "the stream's first message, sent before they are known (a final CastMessage follows).")
    characters: list[str] = Field(description="The characters' names, in the cast's order.")
    cast: CastPlan = Field(description="The cast plan: every character's plan as planned, the interactions.")
    spacing: CastSpacing | None = Field(
        default=None, description="How close the characters came, as generated (null while `final` is false).")
    seeds: list[int] = Field(description="Each character's seed (the request's for the first), in the cast's order.")
    regenerations: int = Field(
        default=0, ge=0, description="Character generations after the first pass (clips shared at once, waits).")
    warnings: list[str] = Field(default_factory=list, description="Things a person should know (waits, faults left).")


StreamMessage = Annotated[
    PlanMessage | PickMessage | FramesMessage | DoneMessage | ErrorMessage | CastMessage, Field(discriminator="type")
]


class GenerateResult(BaseModel):
    """The whole result at once (format 'json', `storymotion generate -o OUT.json`)."""

    plan: Plan = Field(description="The schedule the motion follows.")
    skeleton: SkeletonMessage = Field(description="The skeleton the frames animate.")
    nframes: int = Field(ge=1, description="Number of frames.")
    fps: float = Field(gt=0, description="Frame rate, frames/second.")
    picks: list[Pick] = Field(description="Retrieval's report, one per pick, in order.")
    frames: list[Frame] = Field(description="Every frame, in order.")
    metrics: Metrics = Field(description="Quality metrics.")
    sources: list[SourceClip] = Field(description="Database clips used.")
    attribution: str = Field(description="Licence and attribution text of the motion data.")
    timeline: list[SegmentTiming] = Field(
        default_factory=list, description="Every segment's times as generated (native 30 fps frames)."
    )
    synthesized_frames: int = Field(default=0, description="Native frames generated by the blender (transitions).")
    synthesized_share: float = Field(default=0.0, description="synthesized_frames / all native frames, [0, 1].")
    input_plan: ResultInputPlan = None
    content_hash: ResultContentHash = None
    from_frame: ResultFromFrame = 0
    changed_segment: ResultChangedSegment = None


class CharacterResult(BaseModel):
    """One character of a story with several characters, generated (CastResult.characters)."""

    name: str = Field(description="The character's name (a CastMember name).")
    style: str | None = Field(default=None, description="The style the story gives the character; null = any.")
    seed: int = Field(ge=0, description="The seed its clips were chosen with.")
    plan: Plan = Field(description="Its plan with every segment's times as generated (waits included).")
    nframes: int = Field(ge=0, description="Number of its frames (at the result's fps); it stands at its last after.")
    frames: list[Frame] = Field(description="Every frame, in order, on the shared clock (frame k at t = k / fps).")
    picks: list[Pick] = Field(description="Retrieval's report, one per pick, in order.")
    metrics: Metrics = Field(description="Quality metrics of this character's motion.")
    timeline: list[SegmentTiming] = Field(default_factory=list, description="Its segments' times as generated.")
    sources: list[SourceClip] = Field(default_factory=list, description="Database clips it uses.")
    synthesized_share: float = Field(default=0.0, description="Share of its native frames the blender generated.")


class CastResult(BaseModel):
    """The whole result of a story with several characters at once (format 'json'); a story with
    one character gives a GenerateResult, unchanged."""

    kind: Literal["cast"] = Field(default="cast", description="Discriminator against a GenerateResult.")
    skeleton: SkeletonMessage = Field(description="The skeleton every character's frames animate.")
    fps: float = Field(gt=0, description="Frame rate, frames/second.")
    nframes: int = Field(ge=0, description="Frames of the longest character's motion.")
    characters: list[CharacterResult] = Field(description="Every character, in the cast's order.")
    cast: CastPlan = Field(description="The cast plan as planned (every character's plan, the interactions).")
    spacing: CastSpacing = Field(description="How close the characters came, as generated.")
    seeds: list[int] = Field(default_factory=list, description="Each character's seed, in the cast's order.")
    regenerations: int = Field(default=0, ge=0, description="Character generations after the first pass.")
    attribution: str = Field(description="Licence and attribution text of the motion data.")
    warnings: list[str] = Field(default_factory=list, description="Things a person should know.")


__all__ = [
    "JOB_RESULT_FORMATS",
    "CastMessage",
    "CastResult",
    "CastSpacing",
    "CharacterResult",
    "MEDIA_TYPES",
    "DoneMessage",
    "ErrorMessage",
    "Frame",
    "FramesMessage",
    "GenerateRequest",
    "GenerateResult",
    "Metrics",
    "JobResultFormat",
    "OutputFormat",
    "PickMessage",
    "PlanMessage",
    "SegmentTiming",
    "SourceClip",
    "StreamMessage",
]
