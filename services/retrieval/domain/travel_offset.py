"""How much to turn a locomotion clip off the plan's facing so that it travels along the route.

The plan gives a locomotion segment a route and a facing at each point: forward walks face
along the route, "walks 4 m to the left" faces ahead while the route runs to the left (90
degrees off). A clip travels at its own angle to its facing: about 0 for a walk, 180 for a
walk backward, and 10 to 55 degrees for the database's "walk sideways" takes (the actors walk
to the side half turned, not in a true side step). Held to the plan's facing, such a clip walks
against the path follower's clamp while the clamp drags it sideways (feet sliding, the hip at
the clamp's edge, the end never reached). Turned by the difference, it walks its own walk along
the route. A difference up to `min_deg` is left alone: a walk's own sway and a turning clip's
chord stay a few degrees off and are the follower's to correct.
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


def travel_offset_deg(clip_travel_deg: float | None, route_heading_deg: float, route_facing_deg: float,
                      min_deg: float) -> float:
    """Degrees to add to the route's facing so that a clip travelling at `clip_travel_deg` to its
    facing heads along the route (heading `route_heading_deg`, planned facing
    `route_facing_deg`); 0 when the clip does not travel or the difference is at most min_deg."""
    if clip_travel_deg is None:
        return 0.0
    planned = float(wrap_angle_deg(route_heading_deg - route_facing_deg))
    offset = float(wrap_angle_deg(planned - clip_travel_deg))
    return offset if abs(offset) > min_deg else 0.0


__all__ = ["MIN_TRAVEL_M", "clip_travel_angle_deg", "travel_offset_deg"]
