"""Evaluating the schedule S(t): position, facing, text and segment at any time t.

Pure functions over a `proto.v1.plan.Plan`; this is what retrieval and the blender use to
read a plan, so they need no knowledge of how it was made.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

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
    starts = [s.start_s for s in plan.segments]
    i = bisect.bisect_right(starts, t_s) - 1
    return min(max(i, 0), len(plan.segments) - 1)


def _lerp_angle(a: float, b: float, w: float) -> float:
    d = (b - a + 180.0) % 360.0 - 180.0
    return (a + w * d) % 360.0


def plan_position_at(plan: Plan, t_s: float) -> PlanSample:
    """S(t): the character's planned ground position, facing and action text at time t_s.

    t_s is clamped to [0, plan.duration_s]. Within a locomotion segment the path samples
    (plan.fps apart) are interpolated linearly; an action segment stands at path[0].
    """
    t = min(max(float(t_s), 0.0), plan.duration_s)
    i = plan_segment_at(plan, t)
    seg = plan.segments[i]
    if len(seg.path) == 1:
        (x, z), facing = seg.path[0], seg.facing[0]
    else:
        u = (t - seg.start_s) * plan.fps
        k = min(max(int(u), 0), len(seg.path) - 2)
        w = min(max(u - k, 0.0), 1.0)
        (x0, z0), (x1, z1) = seg.path[k], seg.path[k + 1]
        x, z = x0 + w * (x1 - x0), z0 + w * (z1 - z0)
        facing = _lerp_angle(seg.facing[k], seg.facing[k + 1], w)
    return PlanSample(float(x), float(z), float(facing), seg.text, i, seg.kind, seg.action)


def plan_positions_at(plan: Plan, t_s: np.ndarray) -> np.ndarray:
    """(N, 2): `plan_position_at(plan, t).x, .z` for every t of `t_s` (N,), seconds, at once
    (the same clamping, segment choice and interpolation; a benchmark samples every frame of
    several characters many times)."""
    if not plan.segments:
        raise ValueError("the plan has no segments")
    t = np.clip(np.asarray(t_s, dtype=np.float64), 0.0, plan.duration_s)
    starts = np.asarray([s.start_s for s in plan.segments])
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(plan.segments) - 1)
    out = np.empty((len(t), 2))
    for i in np.unique(idx):
        seg = plan.segments[int(i)]
        m = idx == i
        path = np.asarray(seg.path, dtype=np.float64)
        if len(path) == 1:
            out[m] = path[0]
            continue
        u = (t[m] - seg.start_s) * plan.fps
        k = np.clip(u.astype(np.int64), 0, len(path) - 2)
        w = np.clip(u - k, 0.0, 1.0)[:, None]
        out[m] = path[k] + w * (path[k + 1] - path[k])
    return out


def plan_facing_at(plan: Plan, t_s: float) -> float:
    """Facing at t_s, degrees (0 = +Z, 90 = +X)."""
    return plan_position_at(plan, t_s).facing_deg


def plan_frames(plan: Plan) -> int:
    """Number of frames the plan spans at plan.fps."""
    return int(round(plan.duration_s * plan.fps))
