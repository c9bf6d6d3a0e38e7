"""Paths of the moves relative to the character (motion_language.py's steps), through a scene.

Conventions (motioncore, GUIDE.md): ground points (x, z) in metres; a heading in degrees,
0 = +Z, 90 = +X, so the unit vector is (sin h, cos h); + turns to the left (counter-clockwise
seen from above). Every function is pure: arrays in, new arrays out.

A straight move that would leave the bounds or come closer than the clearance to an obstacle
is routed around it (paths.SceneGraph.route) when its end point is free, else shortened to the
free length (`free_length`); `blocker` names what is in the way (timeline.Timeline.relative).
"""

from __future__ import annotations

import math

import numpy as np

from proto.v1.plan import Scene
from services.scheduler.domain.paths import SceneGraph

RESOLUTION_M = 0.05  # the free length is found to within this, metres
TURN_RADIUS_M = 0.6  # radius of a turning walk's arc ("turns left"), metres
IN_PLACE_RADIUS_M = 0.25  # ... of a turn on the spot (the data has no turn without steps), metres
CIRCLE_RADIUS_M = 1.5  # "walks in a circle", metres


def unit(heading_deg: float) -> np.ndarray:
    """(2,) ground unit vector of a heading."""
    a = math.radians(heading_deg)
    return np.array([math.sin(a), math.cos(a)])


def straight(origin: np.ndarray, heading_deg: float, length_m: float) -> np.ndarray:
    """(2, 2) the segment from `origin` (2,) along `heading_deg` for `length_m` metres."""
    o = np.asarray(origin, dtype=np.float64)
    return np.stack([o, o + length_m * unit(heading_deg)])


def free_length(graph: SceneGraph, origin: np.ndarray, heading_deg: float, length_m: float) -> float:
    """The longest part (metres, <= length_m) of the straight move that stays in the bounds
    and clear of obstacles (0 when even the start is not free)."""
    if graph.polyline_free(straight(origin, heading_deg, length_m)):
        return length_m
    lo, hi = 0.0, length_m
    while hi - lo > RESOLUTION_M:
        mid = 0.5 * (lo + hi)
        if graph.polyline_free(straight(origin, heading_deg, mid)):
            lo = mid
        else:
            hi = mid
    return lo


def blocker(scene: Scene, point: np.ndarray) -> str:
    """What stops a move at `point` (2,): the scene's edge or the nearest obstacle, in words."""
    p = np.asarray(point, dtype=np.float64)
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    edge = float(min((p - lo).min(), (hi - p).min()))
    best, best_d = None, math.inf
    for i, ob in enumerate(scene.obstacles):
        if ob.kind == "circle":
            d = float(np.linalg.norm(p - np.asarray(ob.center)) - ob.radius)
            where = f"circle at ({ob.center[0]:g}, {ob.center[1]:g})"
        elif ob.kind == "polygon":
            pts = np.asarray(ob.points, dtype=np.float64)
            d = float(np.linalg.norm(pts.mean(0) - p))
            where = f"polygon around ({pts.mean(0)[0]:.1f}, {pts.mean(0)[1]:.1f})"
        else:
            continue
        if d < best_d:
            best, best_d = f"obstacle {i} ({where})", d
    if best is None or edge < best_d:
        return "the scene's edge"
    return best


def arc(origin: np.ndarray, heading_deg: float, turn_deg: float, radius_m: float) -> np.ndarray:
    """(N, 2) a walk along a circular arc of `radius_m` from `origin`, starting along
    `heading_deg` and turning by `turn_deg` (+ = left); N >= 9 points, about 0.05 m apart."""
    length = abs(math.radians(turn_deg)) * radius_m
    n = max(8, int(math.ceil(length / 0.05)))
    headings = np.radians(heading_deg + turn_deg * (np.arange(n) + 0.5) / n)
    steps = (length / n) * np.stack([np.sin(headings), np.cos(headings)], axis=1)
    o = np.asarray(origin, dtype=np.float64)
    return np.concatenate([o[None, :], o + np.cumsum(steps, axis=0)])


def fitting_arc(graph: SceneGraph, origin: np.ndarray, heading_deg: float, turn_deg: float,
                radius_m: float) -> np.ndarray | None:
    """`arc` at the largest radius (from radius_m, halving to a fifth of it) that stays clear,
    else None."""
    r = radius_m
    while r >= radius_m / 5:
        pts = arc(origin, heading_deg, turn_deg, r)
        if graph.polyline_free(pts):
            return pts
        r *= 0.5
    return None
