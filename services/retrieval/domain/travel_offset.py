"""How much to turn a locomotion clip off the plan's facing so that it travels along the route.

The plan gives a locomotion segment a route and a facing at each point: forward walks face
along the route, "walks 4 m to the left" faces ahead while the route runs to the left (90
degrees off). A clip travels at its own angle to its facing: about 0 for a walk, 180 for a
walk backward, and 10 to 55 degrees for the database's "walk sideways" takes (the actors walk
to the side half turned, not in a true side step). Held to the plan's facing, such a clip walks
against the path follower's clamp while the clamp drags it sideways (feet sliding, the hip at
the clamp's edge, the end never reached). Turned by the difference, it walks its own walk along
the route. Only where the plan itself walks off its facing (more than `min_deg`: to the side,
diagonally), and only a difference of more than `min_deg`: a forward walk keeps its facing (a
turning clip's chord can run 30 degrees off it, and is the follower's to bend), and so does a
walk backward played by a backward take.
"""

from __future__ import annotations

import numpy as np

from motioncore.character import direction_to_angle_deg, wrap_angle_deg

MIN_TRAVEL_M = 0.2  # a clip that moves less than this over the window has no direction of travel


def clip_travel_angle_deg(origin: np.ndarray, facing: np.ndarray) -> float | None:
    """The clip's direction of travel relative to its mean facing over a window, degrees
    (+ = to its left); None when it does not travel. origin: (K, 2) ground root positions,
    facing: (K,) degrees, in the clip's own space."""
    origin = np.asarray(origin, dtype=np.float64).reshape(-1, 2)
    moved = origin[-1] - origin[0]
    if len(origin) < 2 or float(np.linalg.norm(moved)) < MIN_TRAVEL_M:
        return None
    r = np.radians(np.asarray(facing, dtype=np.float64))
    mean_facing = float(np.degrees(np.arctan2(np.sin(r).mean(), np.cos(r).mean())))
    return float(wrap_angle_deg(float(direction_to_angle_deg(moved)) - mean_facing))


def planned_travel_angle_deg(points: np.ndarray, facing: np.ndarray) -> float:
    """The plan's direction of travel relative to its facing along a whole route, degrees
    (+ = to the left): the median over its steps, so a corner's few samples (where a smoothed
    facing trails the path) do not count. points: (N, 2), facing: (N,) degrees; 0 for a route
    without steps."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    step = np.diff(points, axis=0)
    moving = np.linalg.norm(step, axis=1) > 1e-9
    if not moving.any():
        return 0.0
    angles = wrap_angle_deg(direction_to_angle_deg(step[moving]) - np.asarray(facing, dtype=np.float64)[:-1][moving])
    return float(np.median(angles))


def travel_offset_deg(clip_travel_deg: float | None, planned_deg: float, min_deg: float) -> float:
    """Degrees to add to the route's facing so that a clip travelling at `clip_travel_deg` to its
    facing travels at the plan's `planned_deg` to it (planned_travel_angle_deg); 0 when the clip
    does not travel, when the plan walks within min_deg of its facing, or when the difference is
    at most min_deg."""
    planned = float(wrap_angle_deg(planned_deg))
    if clip_travel_deg is None or abs(planned) <= min_deg:
        return 0.0
    offset = float(wrap_angle_deg(planned - clip_travel_deg))
    return offset if abs(offset) > min_deg else 0.0


__all__ = ["MIN_TRAVEL_M", "clip_travel_angle_deg", "planned_travel_angle_deg", "travel_offset_deg"]
