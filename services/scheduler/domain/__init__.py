"""Scheduler domain: story + scene -> timed, scene-grounded Plan (paper Section 3.1).

Public API:
    Scheduler(settings).plan(story, scene, backend="rules"|"llm", vocabulary=None) -> Plan
    Scheduler(settings).plan_story(...) -> Plan (one character, as plan()) | CastPlan (several)
    plan_position_at(plan, t_s) -> PlanSample(x, z, facing_deg, text, segment_index, kind, action)
    plan_positions_at(plan, times) -> (N, 2) ground positions, the same at many times at once
    plan_segment_at(plan, t_s) -> int;  plan_facing_at(plan, t_s) -> float
    load_scene(scene_dict_or_json, clearance_m) -> Scene
    SchedulerError and subclasses (each with .type, .field, .status, .envelope())
"""

from services.scheduler.domain.errors import (
    EmptyStory,
    InvalidDuration,
    InvalidRequest,
    InvalidScene,
    NoActions,
    PlanTooLarge,
    SchedulerError,
    StoryTooLong,
    TooManyCharacters,
    UnknownCharacter,
    UnknownLocation,
    UnreachableLocation,
)
from services.scheduler.domain.sampling import (
    PlanSample,
    plan_facing_at,
    plan_frames,
    plan_position_at,
    plan_positions_at,
    plan_segment_at,
)
from services.scheduler.domain.scene import load_scene
from services.scheduler.domain.scheduler import Scheduler

__all__ = [
    "EmptyStory", "InvalidDuration", "InvalidRequest", "InvalidScene", "NoActions",
    "PlanSample", "PlanTooLarge", "Scheduler", "SchedulerError", "StoryTooLong",
    "TooManyCharacters", "UnknownCharacter", "UnknownLocation", "UnreachableLocation", "load_scene",
    "plan_facing_at", "plan_frames", "plan_position_at", "plan_positions_at", "plan_segment_at",
]
