"""A plan as input: what a game server or an editor sends instead of a story.

A PlanInput is a list of segments in time order, each a command: go somewhere (a named place
of the scene or a target position [x, z]) or perform an action (where the character stands,
or after walking to a place or target). The scheduler times it (path planning around the
scene's obstacles, speeds measured on the motion database) into the timed proto.v1.plan.Plan
that retrieval and the blender follow, exactly as it times a parsed story.

Conventions (proto.v1.plan): metres on the ground plane (x, z), Y up; a facing angle is in
degrees, 0 = +Z, 90 = +X; time in seconds from the start of the animation.

A timed Plan (`storymotion plan --json`, the `plan` of any result) is accepted wherever a
PlanInput is: `PlanInput.model_validate` converts it (`plan_input_from_timed`): each segment
keeps its kind, action, text, style and place; a locomotion segment without a place gets its
path's last point as `target` (none when the path returns to where it began: a walk about);
its stated duration is kept. The scheduler re-plans that input, so paths are the planner's
again (the same places and durations, not necessarily the same samples).

Stable contract (v1): fields may be added with defaults, never renamed or removed.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from proto.v1.plan import GaitSpeed, Point2, Scene

# A locomotion segment whose stated path ends within this of where it began walks about
# (no target) when a timed plan is read as input, metres.
LOOP_CLOSE_M = 0.05

PLAN_INPUT_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)

# The example of the OpenAPI document: coordinates and vocabulary names only, no prose.
EXAMPLE: dict[str, Any] = {
    "segments": [
        {"kind": "locomotion", "action": "walk", "target": [4.0, -6.0]},
        {"kind": "action", "action": "wave-right-hand", "facing": 90.0, "duration_s": 3.0},
        {"kind": "locomotion", "action": "run", "target": [-8.0, -10.0], "duration_s": "until_arrival"},
        {"kind": "action", "action": "bow", "repetitions": 2},
        {"kind": "locomotion", "action": "walk", "duration_s": 4.0, "style": "happy"},
    ]
}


class PlanInputSegment(BaseModel):
    """One command: go (locomotion) or act (action)."""

    model_config = PLAN_INPUT_CONFIG

    kind: Literal["locomotion", "action"] = Field(
        description="'locomotion': move to `place` / `target` (or walk about for `duration_s` without either); "
        "'action': perform `action` where the character stands (after walking to `place` / `target` if given)."
    )
    action: str | None = Field(
        default=None, min_length=1, max_length=64,
        description="Motion content name of the vocabulary (GET /v1/vocabulary shows the captions), e.g. 'walk', "
        "'run', 'dash', 'walk-left', 'wave-right-hand', 'bow'. Locomotion: null = 'walk'. Action: null needs `text`.",
    )
    text: str | None = Field(
        default=None, min_length=1, max_length=200,
        description="Caption retrieval matches clips against, e.g. 'wave with the right hand'; null = the "
        "caption of (`action`, `style`).",
    )
    place: str | None = Field(
        default=None, min_length=1, max_length=64,
        description="Named location of the scene (its name or an alias); give at most one of `place` and `target`.",
    )
    target: Point2 | None = Field(
        default=None,
        description="Target ground position [x, z], metres, inside the scene bounds and clear of obstacles.",
    )
    facing: float | None = Field(
        default=None, ge=-360.0, le=360.0,
        description="Action: facing while acting, degrees (0 = +Z, 90 = +X); null = the place's facing or the "
        "current heading. Locomotion: the heading on arrival, which a following action keeps.",
    )
    duration_s: float | Literal["until_arrival"] | None = Field(
        default=None,
        description="Seconds (> 0), or 'until_arrival' (locomotion to a place / target: as long as the path "
        "takes at the gait's measured speed). Null: 'until_arrival' for locomotion, the action's default "
        "duration times `repetitions` for an action. Locomotion with neither place nor target needs seconds.",
    )
    start_s: float | None = Field(
        default=None, ge=0.0,
        description="Optional start time, seconds from t = 0; must not be before the previous segment's planned "
        "end (overlap: 422); a later start is filled with walking about. Null: right after the previous segment.",
    )
    style: str | None = Field(
        default=None, min_length=1, max_length=32,
        description="Style name of the vocabulary, e.g. 'happy', 'old', 'tired'; null = normal.",
    )
    repetitions: int = Field(
        default=1, ge=1, le=20,
        description="Action: times the gesture is performed (its default duration is multiplied); ignored when "
        "`duration_s` is given.",
    )

    @field_validator("duration_s")
    @classmethod
    def _positive(cls, value: float | str | None) -> float | str | None:
        if isinstance(value, float | int) and value <= 0:
            raise ValueError("duration_s must be > 0 seconds or 'until_arrival'")
        return value

    @model_validator(mode="after")
    def _one_destination(self) -> PlanInputSegment:
        if self.place is not None and self.target is not None:
            raise ValueError("give at most one of `place` and `target`")
        return self


class PlanInput(BaseModel):
    """A plan as input: timed by the scheduler against the request's scene (422s name
    `plan.segments[i].<field>`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, json_schema_extra={"examples": [EXAMPLE]})

    version: Literal["v1"] = Field(default="v1", description="Protocol version.")
    segments: list[PlanInputSegment] = Field(
        min_length=1, max_length=2000,
        description="Segments in time order (the scheduler's segment limit applies to the timed plan too).",
    )

    @model_validator(mode="before")
    @classmethod
    def _timed_plan(cls, data: object) -> object:
        if isinstance(data, dict) and "segments" in data and ("duration_s" in data or "backend" in data):
            return plan_input_from_timed(data)
        if isinstance(data, BaseModel) and hasattr(data, "backend") and hasattr(data, "duration_s"):
            return plan_input_from_timed(data.model_dump(mode="json"))
        return data


def plan_input_from_timed(plan: dict[str, Any]) -> dict[str, Any]:
    """A timed Plan (its JSON dict) -> the PlanInput dict that asks for the same segments."""
    out = []
    for seg in plan.get("segments") or []:
        if not isinstance(seg, dict):
            out.append(seg)  # validation names it
            continue
        item: dict[str, Any] = {"kind": seg.get("kind"), "action": seg.get("action"), "style": seg.get("style")}
        if seg.get("text"):
            item["text"] = seg["text"]
        path = seg.get("path") or []
        start, end = seg.get("start_s"), seg.get("end_s")
        stated = isinstance(start, int | float) and isinstance(end, int | float) and end > start
        if seg.get("location"):
            item["place"] = seg["location"]
        elif seg.get("kind") == "locomotion" and len(path) >= 2:
            first, last = path[0], path[-1]
            loop = sum((float(a) - float(b)) ** 2 for a, b in zip(first, last, strict=False)) ** 0.5 <= LOOP_CLOSE_M
            if not loop:
                item["target"] = [float(v) for v in last]
        if stated and (seg.get("kind") == "action" or seg.get("duration_source") in ("story", "fill", "default")
                       or "target" not in item and "place" not in item):
            item["duration_s"] = round(float(end or 0.0) - float(start or 0.0), 6)
        facing = seg.get("facing") or []
        if seg.get("kind") == "action" and facing:
            item["facing"] = float(facing[0]) % 360.0
        out.append({k: v for k, v in item.items() if v is not None})
    return {"version": "v1", "segments": out}


class PreviousResult(BaseModel):
    """A result a request edits: what the result carried (GenerateResult / DoneMessage)."""

    model_config = ConfigDict(extra="forbid")

    plan: PlanInput = Field(description="The plan input of the previous result (its `input_plan`), or its timed plan.")
    seed: int = Field(ge=0, le=2**31 - 1, strict=True, description="The previous result's seed.")
    content_hash: str = Field(
        min_length=64, max_length=64, pattern="^[0-9a-f]{64}$",
        description="The previous result's `content_hash` (sha-256, hex): plan + seed + generation settings + "
        "database and model versions. Another database or model version: 409.",
    )


class PlanInputRequest(BaseModel):
    """Body of the scheduler's POST /v1/plan/input: time a plan input in a scene."""

    model_config = ConfigDict(extra="forbid")

    plan: PlanInput = Field(description="The plan input.")
    scene: Scene = Field(description="The scene, inline.")
    vocabulary: list[str] | None = Field(
        default=None, description="Motion captions of the database (their action names are accepted as actions)."
    )
    gait_speeds: list[GaitSpeed] | None = Field(
        default=None, max_length=2000, description="Measured gait speeds, as PlanRequest.gait_speeds."
    )


__all__ = ["EXAMPLE", "PlanInput", "PlanInputRequest", "PlanInputSegment", "PreviousResult", "plan_input_from_timed"]
