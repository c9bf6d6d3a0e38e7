"""Evaluating the schedule S(t): position, facing, text and segment at any time t.

Pure functions over a `proto.v1.plan.Plan`, on the one sampler of S(t) (motioncore.schedule,
which retrieval and the gateway's metrics read plans with too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motioncore.character import direction_to_angle_deg
from motioncore.schedule import (
    schedule_path_directions,
    schedule_path_positions,
    schedule_positions,
    schedule_segment_index,
)
from proto.v1.plan import Plan


@dataclass(frozen=True)
class PlanSample:
    x: float  # ground position x, metres
    z: float  # ground position z, metres
    facing_deg: float  # facing, degrees; 0 = +Z, 90 = +X
    text: str  # the active segment's action phrase
    segment_index: int  # index into plan.segments
    kind: str  # 'locomotion' | 'action'
    action: str  # vocabulary content name


def plan_segment_at(plan: Plan, t_s: float) -> int:
    """Index of the segment active at t_s (start_s <= t < end_s; t is clamped to the plan)."""
    if not plan.segments:
        raise ValueError("the plan has no segments")
    return int(schedule_segment_index([s.start_s for s in plan.segments], [t_s])[0])


def plan_position_at(plan: Plan, t_s: float) -> PlanSample:
    """S(t): the character's planned ground position, facing and action text at time t_s.

    t_s is clamped to [0, plan.duration_s]. Within a locomotion segment the path samples
    (plan.fps apart) are interpolated linearly in time, the facings as unit vectors; an action
    segment stands at path[0] (motioncore.schedule).
    """
    t = np.array([min(max(float(t_s), 0.0), plan.duration_s)])
    i = plan_segment_at(plan, float(t[0]))
    seg = plan.segments[i]
    stands = seg.kind == "action"
    (x, z), = schedule_path_positions(seg.path, seg.start_s, plan.fps, t, stands=stands)
    direction = schedule_path_directions(seg.facing, seg.start_s, plan.fps, t, stands=stands)
    facing = float(direction_to_angle_deg(direction)[0]) % 360.0
    return PlanSample(float(x), float(z), facing, seg.text, i, seg.kind, seg.action)


def plan_positions_at(plan: Plan, t_s: np.ndarray) -> np.ndarray:
    """(N, 2): `plan_position_at(plan, t).x, .z` for every t of `t_s` (N,), seconds, at once
    (the same clamping, segment choice and interpolation; a benchmark samples every frame of
    several characters many times)."""
    if not plan.segments:
        raise ValueError("the plan has no segments")
    t = np.clip(np.asarray(t_s, dtype=np.float64), 0.0, plan.duration_s)
    segs = plan.segments
    return schedule_positions([s.start_s for s in segs], [s.path for s in segs],
                              [s.kind == "action" for s in segs], plan.fps, t)


def plan_facing_at(plan: Plan, t_s: float) -> float:
    """Facing at t_s, degrees (0 = +Z, 90 = +X)."""
    return plan_position_at(plan, t_s).facing_deg


def plan_frames(plan: Plan) -> int:
    """Number of frames the plan spans at plan.fps."""
    return int(round(plan.duration_s * plan.fps))
