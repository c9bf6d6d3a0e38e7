"""Ground-plane geometry over numpy arrays: distances from points and segments to obstacles.

Points are (N, 2) float64 arrays of (x, z) metres. A scene's obstacles are flattened once into
`ObstacleSet` (disc centres/radii, polygon edges: the primitives every kind of obstacle is made
of, obstacles.py) so that every query is a few vectorised numpy expressions, not Python loops
over obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from proto.v1.plan import Scene


@dataclass(frozen=True)
class ObstacleSet:
    centers: np.ndarray  # (C, 2) circle centres, metres
    radii: np.ndarray  # (C,) circle radii, metres
    edge_a: np.ndarray  # (E, 2) polygon edge start points
    edge_b: np.ndarray  # (E, 2) polygon edge end points
    edge_poly: np.ndarray  # (E,) index of the polygon each edge belongs to
    npolys: int
    bounds_min: np.ndarray  # (2,)
    bounds_max: np.ndarray  # (2,)


def obstacle_set(scene: Scene) -> ObstacleSet:
    """The scene's obstacles flattened (obstacles.obstacle_set: each kind gives its discs and polygons)."""
    from services.scheduler.domain.obstacles import obstacle_set as flatten  # it imports this module

    return flatten(scene)


def _point_segment_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to segments a-b (..., 2), broadcasting."""
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / denom, 0.0, 1.0)
    d = p - (a + t[..., None] * ab)
    return np.sqrt(np.sum(d * d, axis=-1))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def inside_polygons(points: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """(N,) bool: point lies inside some polygon (even-odd rule)."""
    if obs.npolys == 0 or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    p = points[:, None, :]
    a, b = obs.edge_a[None], obs.edge_b[None]
    crosses = (a[..., 1] > p[..., 1]) != (b[..., 1] > p[..., 1])
    dz = b[..., 1] - a[..., 1]
    safe = np.where(np.abs(dz) < 1e-18, 1e-18, dz)
    x_at = a[..., 0] + (p[..., 1] - a[..., 1]) * (b[..., 0] - a[..., 0]) / safe
    hit = crosses & (p[..., 0] < x_at)  # (N, E)
    counts = np.zeros((len(points), obs.npolys), dtype=np.int64)
    for k in range(obs.npolys):  # few polygons; edges vectorised
        counts[:, k] = hit[:, obs.edge_poly == k].sum(axis=1)
    return np.any(counts % 2 == 1, axis=1)


def points_clearance(points: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """(N,) signed distance from each point to the nearest obstacle, metres (< 0 inside)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    best = np.full(len(points), np.inf)
    if len(obs.radii):
        d = np.linalg.norm(points[:, None, :] - obs.centers[None], axis=-1) - obs.radii[None]
        best = np.minimum(best, d.min(axis=1))
    if len(obs.edge_a):
        d = _point_segment_dist(points[:, None, :], obs.edge_a[None], obs.edge_b[None]).min(axis=1)
        d = np.where(inside_polygons(points, obs), -d, d)
        best = np.minimum(best, d)
    return best


def inside_bounds(points: np.ndarray, obs: ObstacleSet, margin: float = 0.0) -> np.ndarray:
    """(N,) bool: point within the bounds shrunk by `margin` metres."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lo, hi = obs.bounds_min + margin, obs.bounds_max - margin
    return np.all((points >= lo - 1e-9) & (points <= hi + 1e-9), axis=1)


def segments_clearance(
    a: np.ndarray, b: np.ndarray, obs: ObstacleSet, endpoints_clear: bool = False
) -> np.ndarray:
    """(M,) distance from each segment a[i]-b[i] to the nearest obstacle boundary, metres.

    Zero when a segment crosses a polygon edge. A segment whose endpoints are both outside
    every polygon and that crosses no edge is outside them all, so callers check endpoints
    with `points_clearance` first.

    endpoints_clear=True: the caller knows every endpoint is at least the wanted clearance
    from every polygon edge. Two non-crossing segments are closest at an endpoint of one of
    them, so only the polygon vertices' distances to the segment remain to be computed (the
    result is then exact wherever it is below that clearance, which is all a yes/no test needs).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    best = np.full(len(a), np.inf)
    if len(obs.radii):
        d = _point_segment_dist(obs.centers[None], a[:, None], b[:, None]) - obs.radii[None]
        best = np.minimum(best, d.min(axis=1))
    if len(obs.edge_a):
        p, q = a[:, None], b[:, None]
        r, s = obs.edge_a[None], obs.edge_b[None]
        if endpoints_clear:  # every vertex is some edge's start: edge_a covers them all
            d = _point_segment_dist(r, p, q)
        else:
            d = np.minimum(
                np.minimum(_point_segment_dist(p, r, s), _point_segment_dist(q, r, s)),
                np.minimum(_point_segment_dist(r, p, q), _point_segment_dist(s, p, q)),
            )
        d1, d2 = _cross(q - p, r - p), _cross(q - p, s - p)
        d3, d4 = _cross(s - r, p - r), _cross(s - r, q - r)
        crossing = (d1 * d2 < 0) & (d3 * d4 < 0)
        d = np.where(crossing, 0.0, d)
        best = np.minimum(best, d.min(axis=1))
    return best


def polygon_area(points: np.ndarray) -> float:
    """Signed area (shoelace), square metres; > 0 counter-clockwise in (x, z)."""
    x, z = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))


def heading_deg(dx: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """Facing angle of a ground direction, degrees in [0, 360): 0 = +Z, 90 = +X."""
    return np.mod(np.degrees(np.arctan2(dx, dz)), 360.0)


def segments_free(a: np.ndarray, b: np.ndarray, obs: ObstacleSet, clearance: float) -> np.ndarray:
    """(M,) bool: segment a[i]-b[i] keeps `clearance` from every obstacle.

    Precondition: every endpoint already keeps the clearance (then only circle centres,
    polygon vertices and edge crossings can make a segment fail; see `segments_clearance`).
    A bounding-box broad phase keeps the exact tests to the few (segment, obstacle part)
    pairs that are near each other, which makes the scene graph cheap to build.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    blocked = np.zeros(len(a), dtype=bool)
    tol = 1e-9
    if len(obs.radii):
        reach = (obs.radii + clearance)[None, :, None]
        c = obs.centers[None]
        m, k = np.nonzero(np.all((c >= lo[:, None] - reach) & (c <= hi[:, None] + reach), axis=2))
        if len(m):
            d = _point_segment_dist(obs.centers[k], a[m], b[m]) - obs.radii[k]
            blocked[m[d < clearance - tol]] = True
    if len(obs.edge_a):
        v = obs.edge_a[None]
        m, k = np.nonzero(np.all((v >= lo[:, None] - clearance) & (v <= hi[:, None] + clearance),
                                 axis=2))
        if len(m):
            d = _point_segment_dist(obs.edge_a[k], a[m], b[m])
            blocked[m[d < clearance - tol]] = True
        elo = np.minimum(obs.edge_a, obs.edge_b)[None]
        ehi = np.maximum(obs.edge_a, obs.edge_b)[None]
        m, k = np.nonzero(np.all((elo <= hi[:, None]) & (ehi >= lo[:, None]), axis=2))
        if len(m):
            p, q, r, s = a[m], b[m], obs.edge_a[k], obs.edge_b[k]
            d1, d2 = _cross(q - p, r - p), _cross(q - p, s - p)
            d3, d4 = _cross(s - r, p - r), _cross(s - r, q - r)
            blocked[m[(d1 * d2 < 0) & (d3 * d4 < 0)]] = True
    return ~blocked
