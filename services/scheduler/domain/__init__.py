"""Scheduler domain: story + scene -> timed, scene-grounded Plan (paper Section 3.1).

Public API:
    Scheduler(settings).plan(story, scene, backend="rules"|"llm", vocabulary=None) -> Plan
    plan_position_at(plan, t_s) -> PlanSample(x, z, facing_deg, text, segment_index, kind, action)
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
    UnknownLocation,
    UnreachableLocation,
)
from services.scheduler.domain.sampling import (
    PlanSample,
    plan_facing_at,
    plan_frames,
    plan_position_at,
    plan_segment_at,
)
from services.scheduler.domain.scene import load_scene
from services.scheduler.domain.scheduler import Scheduler

__all__ = [
    "EmptyStory", "InvalidDuration", "InvalidRequest", "InvalidScene", "NoActions",
    "PlanSample", "PlanTooLarge", "Scheduler", "SchedulerError", "StoryTooLong",
    "UnknownLocation", "UnreachableLocation", "load_scene", "plan_facing_at", "plan_frames",
    "plan_position_at", "plan_segment_at",
]
