"""Scheduler wire messages: the scene a story happens in, and the timed plan it becomes.

Conventions (motioncore): metres on the ground plane (x, z), Y up; a facing angle is in
degrees, 0 = +Z, 90 = +X (so the heading vector is (sin f, cos f)); time in seconds; the plan
rate is 30 fps. Every segment boundary lies on a frame (start_s * fps is an integer).

Stable contract (v1): fields may be added with defaults, never renamed or removed.

S(t): the plan is contiguous in time from 0 to `duration_s`; for a time t the active segment
is the one with start_s <= t < end_s (the last segment also owns t == duration_s). Its
position is `path[(t - start_s) * fps]` (locomotion; linear in time between samples) or
`path[0]` (action). `motioncore.schedule` evaluates that, for every reader of a plan.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from motioncore import CANONICAL_FPS

# A locomotion segment has arrived when the hip is within this ground distance of its path's
# last point, metres; generation ends the segment there (so its end_s is an estimate).
ARRIVAL_RADIUS_M = 0.2

# Scene models refuse NaN and infinities (JSON's NaN / Infinity, which Python's parser reads):
# a scene is checked once, where it enters, and stored requests stay valid JSON.
SCENE_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)

# A ground point (x, z) in metres.
Point2 = Annotated[list[float], Field(min_length=2, max_length=2)]


def _printable(value: str) -> str:
    """Names reach logs, clients, the LLM prompt and the files we write: no control or format
    characters (newline, escape, NUL, bidirectional overrides)."""
    if not value.isprintable():
        raise ValueError("must not hold control characters (newlines, tabs, escapes, NUL, direction overrides)")
    return value


def _text(value: str) -> str:
    """Free text for people: lines and tabs allowed, no other control characters."""
    if not value.replace("\n", " ").replace("\t", " ").isprintable():
        raise ValueError("must not hold control characters other than newlines and tabs")
    return value


# A name a story may use: 1-64 printable characters (names and aliases are stored
# with every job and sent to the planner, so each is bounded).
SceneName = Annotated[str, Field(min_length=1, max_length=64), AfterValidator(_printable)]
MAX_ALIASES = 32
MAX_DESCRIPTION_CHARS = 2000
# Caps on a plan a stage reads from its caller (retrieval, blender): above what the
# scheduler makes (STORYMOTION_SCHEDULER_MAX_SEGMENTS 2,000; a plan of at most 3,600 s at 30 fps),
# so only a plan nobody planned meets them.
MAX_PLAN_SEGMENTS = 10_000
MAX_SEGMENT_SAMPLES = 3600 * 30 + 1
MAX_PLAN_TEXT_CHARS = 20_000
# Characters one story may have (proto.v1.cast); more is a 422 naming them.
MAX_CHARACTERS = 6


# --------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------


class SceneBounds(BaseModel):
    """Axis-aligned walkable rectangle on the ground plane."""

    model_config = SCENE_CONFIG

    min: Point2 = Field(description="Lower corner (x, z), metres.")
    max: Point2 = Field(description="Upper corner (x, z), metres; each > the matching min.")


class SceneStart(BaseModel):
    """Where the character stands at t = 0."""

    model_config = SCENE_CONFIG

    position: Point2 = Field(description="Start position (x, z), metres; inside the bounds.")
    facing: float = Field(default=0.0, description="Start facing, degrees; 0 = +Z, 90 = +X.")


class SceneLocation(BaseModel):
    """A named place a story can refer to."""

    model_config = SCENE_CONFIG

    name: SceneName = Field(description="Canonical name, e.g. 'bench'; 1-64 printable characters.")
    aliases: list[SceneName] = Field(
        default_factory=list, max_length=MAX_ALIASES,
        description="Other names the story may use, e.g. 'the old bench'; at most 32, each 1-64 printable characters.")
    position: Point2 = Field(description="Where the character stands there (x, z), metres.")
    facing: float | None = Field(
        default=None, description="Facing when acting there, degrees (0 = +Z, 90 = +X); null = keep heading."
    )


class CircleObstacle(BaseModel):
    """A round obstacle (tree, fountain)."""

    model_config = SCENE_CONFIG

    kind: Literal["circle"] = Field(description="Discriminator: 'circle'.")
    center: Point2 = Field(description="Centre (x, z), metres.")
    radius: float = Field(gt=0, description="Radius, metres.")


class PolygonObstacle(BaseModel):
    """A polygonal obstacle (building, pond), vertices in order (either winding)."""

    model_config = SCENE_CONFIG

    kind: Literal["polygon"] = Field(description="Discriminator: 'polygon'.")
    points: list[Point2] = Field(min_length=3, max_length=8192,
                                 description="Vertices (x, z), metres; 3 to 8,192, simple.")


Obstacle = Annotated[CircleObstacle | PolygonObstacle, Field(discriminator="kind")]


class Scene(BaseModel):
    """A 2D scene: bounds, start pose, named locations and obstacles (JSON: examples/scenes)."""

    model_config = SCENE_CONFIG

    name: SceneName = Field(description="Scene name, e.g. 'park'; 1-64 printable characters.")
    description: Annotated[str, AfterValidator(_text)] | None = Field(
        default=None, max_length=MAX_DESCRIPTION_CHARS,
        description="Free text for people, at most 2000 characters; ignored by the planner.")
    bounds: SceneBounds = Field(description="Walkable rectangle; every path sample stays inside.")
    start: SceneStart = Field(description="Character pose at t = 0.")
    starts: dict[SceneName, SceneStart] | None = Field(
        default=None, max_length=MAX_CHARACTERS,
        description="Per-character start poses for stories with several characters, keyed by the name the "
        "story uses (e.g. {\"Anna\": {\"position\": [0, -8], \"facing\": 0}}); characters without one start "
        "spread near `start`.")
    locations: list[SceneLocation] = Field(
        max_length=256, description="Named places; names and aliases unique; may be empty (the open floor, "
        "proto.v1.open_floor, has none).",
    )
    obstacles: list[Obstacle] = Field(
        default_factory=list, max_length=256, description="Obstacles; paths keep a clearance from them."
    )


# --------------------------------------------------------------------------------------------
# Plan
# --------------------------------------------------------------------------------------------


class SegmentLayer(BaseModel):
    """An upper-body action played over a locomotion segment ("waves while walking"): the
    segment's root, hips and legs move as its locomotion (so the feet keep the walk's contacts),
    the spine and above as this action, blended per joint over the spine chain
    (services/blender/domain/layered.py). Its clip is looped over the segment's length."""

    model_config = ConfigDict(extra="forbid")

    action: str = Field(max_length=256, description="Canonical upper-body action name, e.g. 'wave-right-hand'.")
    text: str = Field(max_length=MAX_PLAN_TEXT_CHARS,
                      description="Plain English phrase of the action a motion caption would match, e.g. 'wave'.")
    source: str | None = Field(default=None, max_length=MAX_PLAN_TEXT_CHARS,
                               description="The story clause the layer came from, if any.")
    story_span: list[int] | None = Field(
        default=None, min_length=2, max_length=2,
        description="Characters [start, end) of the story the layer came from; null when unknown.")


class Segment(BaseModel):
    """One timed piece of the plan: either moving along a path or acting in place."""

    model_config = ConfigDict(extra="forbid")

    index: int = Field(ge=0, description="Position of this segment in Plan.segments.")
    text: str = Field(max_length=MAX_PLAN_TEXT_CHARS,
                      description="Plain English action phrase a motion caption would match, e.g. 'walk happily'.")
    kind: Literal["locomotion", "action"] = Field(
        description="'locomotion' moves along `path`; 'action' is performed standing at path[0]."
    )
    action: str = Field(
        max_length=256, description="Canonical motion content name from the vocabulary, e.g. 'walk', 'wave-right-hand'."
    )
    gait: Literal["walk", "run", "dash"] | None = Field(default=None, description="Locomotion gait; null for actions.")
    style: str | None = Field(
        default=None, description="Style name from the vocabulary (e.g. 'happy', 'old'); null = normal/unstated."
    )
    start_s: float = Field(ge=0, description="Start time, seconds; a multiple of 1/fps.")
    end_s: float = Field(gt=0, description="End time, seconds; > start_s; equals the next start_s.")
    location: str | None = Field(
        default=None,
        description="Canonical scene location name: the destination (locomotion) or where the action "
        "happens (action); null when not at a named location.",
    )
    path: list[Point2] = Field(
        max_length=MAX_SEGMENT_SAMPLES,
        description="Ground trajectory (x, z), metres. Locomotion: sampled at the plan fps, "
        "round((end_s - start_s) * fps) + 1 samples, first at start_s, last at end_s. "
        "Action: one sample, the standing position."
    )
    facing: list[float] = Field(max_length=MAX_SEGMENT_SAMPLES,
                                description="Facing per path sample, degrees (0 = +Z, 90 = +X); same length as `path`.")
    speed_mps: float | None = Field(
        default=None, description="Mean ground speed of a locomotion segment, metres/second; null for actions."
    )
    duration_source: Literal["story", "path", "default", "fill"] = Field(
        description="Where the duration came from: stated in the story, path length / speed, the "
        "action's default, or idle time filled with walking."
    )
    source: str | None = Field(default=None, max_length=MAX_PLAN_TEXT_CHARS,
                               description="The story clause this segment came from, if any.")
    story_span: list[int] | None = Field(
        default=None, min_length=2, max_length=2,
        description="Characters [start, end) of the story this segment came from (Python string offsets); "
        "null when unknown (e.g. an LLM plan).",
    )
    layer: SegmentLayer | None = Field(
        default=None,
        description="Locomotion only: an upper-body action performed at the same time (SegmentLayer); "
        "null = the whole body moves as `action`.",
    )
    speed_source: Literal["story"] | None = Field(
        default=None,
        exclude_if=lambda v: v is None,  # a segment at the gait's own pace serialises as before the field
        description="Locomotion: 'story' when the story states its speed (m/s, km/h, a pace word such as "
        "'slowly', or a distance in a stated time): its clips may be played faster or slower to reach it "
        "(proto.v1.common.ClipRef.rate). Omitted: the gait's own pace.",
    )


class Plan(BaseModel):
    """The schedule S(t): contiguous segments from t = 0 to duration_s."""

    model_config = ConfigDict(extra="forbid")

    version: Literal["v1"] = Field(default="v1", description="Protocol version.")
    scene: str = Field(description="Name of the scene the plan is grounded in.")
    fps: float = Field(default=CANONICAL_FPS, gt=0, description="Sample rate of locomotion paths, frames/second.")
    duration_s: float = Field(ge=0, description="End time of the last segment, seconds.")
    backend: Literal["rules", "llm"] = Field(
        description="Parser that produced the segments ('llm' falls back to 'rules' with a warning)."
    )
    start_position: Point2 = Field(description="Character position at t = 0 (x, z), metres.")
    start_facing: float = Field(description="Character facing at t = 0, degrees.")
    segments: list[Segment] = Field(max_length=MAX_PLAN_SEGMENTS, description="Segments in time order; contiguous.")
    warnings: list[str] = Field(default_factory=list, description="Things a person should know.")
    # a cast member's plan (proto.v1.cast): its standing fills end on the shared clock; left out
    # of the JSON when false, so a one-character plan reads and hashes as it did
    fills_on_clock: bool = Field(
        default=False, exclude_if=lambda v: not v,
        description="True: each standing fill (duration_source 'fill') ends at its planned end time, not after "
        "its planned length: it stands on when the walk before it arrived early and is cut short (to at least a "
        "few frames) when it arrived late, so the characters of one story meet their ties on one clock.")


class GaitSpeed(BaseModel):
    """Hip ground speed of one locomotion content (and style) as the motion database's clips
    move (motiondb.gait_speeds); the scheduler times locomotion with it."""

    model_config = ConfigDict(extra="forbid")

    content: str = Field(description="Locomotion content label, e.g. 'run'.")
    style: str | None = Field(
        default=None, description="Style label as the database spells it (e.g. 'elderly'); null = all styles."
    )
    steady_mps: float = Field(
        gt=0, description="Steady speed, metres/second: median over clips of each clip's median hip ground "
        "speed after its first second."
    )
    min_mps: float = Field(gt=0, description="Slowest clip's steady speed, metres/second.")
    max_mps: float = Field(gt=0, description="Fastest clip's steady speed, metres/second.")
    accel_s: float = Field(
        default=0.0, ge=0, description="Time from the start of a take to 90 % of steady speed, seconds (median)."
    )
    accel_m: float = Field(default=0.0, ge=0, description="Ground distance covered meanwhile, metres (median).")
    clips: int = Field(default=1, ge=1, description="Number of clips measured.")
    step_m: float | None = Field(
        default=None, gt=0, description="Step length, metres: median hip ground distance between successive "
        "foot contacts (either foot) after the first second; null = not measured (the scheduler's defaults).",
    )


class PlanRequest(BaseModel):
    """Body of POST /v1/plan."""

    model_config = ConfigDict(extra="forbid")

    story: str = Field(description="The story, plain text (size limit: Settings.max_story_chars).")
    scene: Scene | None = Field(
        default=None, description="The scene, inline; null: the open floor (proto.v1.open_floor: 100 m x 100 m, "
        "no obstacles, start at the origin (0, 0) facing +Z).",
    )
    backend: Literal["rules", "llm"] = Field(default="rules", description="Story parser to use.")
    vocabulary: list[str] | None = Field(
        default=None, description="Optional motion captions to show the LLM (from retrieval's vocabulary)."
    )
    gait_speeds: list[GaitSpeed] | None = Field(
        default=None,
        max_length=2000,
        description="Measured gait speeds (metres/second) of the motion database, one row per content and per "
        "(content, style); the gateway sends its database's. Null: the scheduler's built-in constants.",
    )


__all__ = [
    "ARRIVAL_RADIUS_M",
    "CircleObstacle",
    "GaitSpeed",
    "Obstacle",
    "Plan",
    "PlanRequest",
    "PolygonObstacle",
    "Scene",
    "SceneBounds",
    "SceneLocation",
    "SceneStart",
    "Segment",
    "SegmentLayer",
]
