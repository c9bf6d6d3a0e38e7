"""What a user sees of a generated story, as numbers: pure functions over numpy arrays.

Conventions: metres, Y up, ground points (x, z); frames at `fps` (30 in the benchmark).
Nothing here imports the pipeline or motioncore: obstacle geometry, distances and
derivatives are written out again so the scorer shares no code with what it scores. What an
obstacle is made of (its discs and polygons) is the one thing taken from the scheduler's
obstacle interface (services.scheduler.domain.obstacles), so a new kind of obstacle is scored
without a change here; the inside/near tests on those primitives stay this module's own.
"""

from __future__ import annotations

import numpy as np

OBSTACLE_GROWTH_M = 0.15  # an obstacle counts this much larger (the body is not a point)
SKATE_HEIGHT_M = 0.05  # GMD: a foot this close to the floor (above its rest height) is planted
SKATE_SPEED_MPS = 0.5  # ... and sliding when it moves faster than this horizontally


def ground(points: np.ndarray) -> np.ndarray:
    """(..., 3) world points -> (..., 2) ground points (x, z)."""
    points = np.asarray(points, dtype=np.float64)
    if points.shape[-1] != 3:
        raise ValueError(f"points must be (..., 3), got {points.shape}")
    return points[..., [0, 2]]


def ground_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...,) distances between ground points a (..., 2) and b (broadcastable (..., 2))."""
    return np.linalg.norm(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), axis=-1)


# ------------------------------------------------------------------------------ obstacles
def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance of each point (N, 2) to the segment a-b."""
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def inside_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) bool: points (N, 2) strictly inside the simple polygon (K, 2), either winding
    (even-odd ray casting along +x)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=np.float64)
    x, z = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    for (x1, z1), (x2, z2) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        crosses = (z1 > z) != (z2 > z)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x1 + (z - z1) * (x2 - x1) / (z2 - z1)
        inside ^= crosses & (x < x_at)
    return inside


def obstacle_mask(points: np.ndarray, obstacles: list[dict], growth_m: float = OBSTACLE_GROWTH_M) -> np.ndarray:
    """(N,) bool: ground points (N, 2) inside any obstacle grown by `growth_m`.

    obstacles: scene dicts of any registered kind (proto.v1.plan.Scene.obstacles, e.g.
    {"kind": "circle", "center", "radius"}), each the union of its discs and polygons. A
    polygon grown by g is every point inside it or within g of its boundary.
    """
    from services.scheduler.domain.obstacles import shape_of

    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hit = np.zeros(len(points), dtype=bool)
    for obs in obstacles:
        shape = shape_of(obs)
        for x, z, r in shape.discs():
            hit |= ground_distances(points, np.array([x, z])) < float(r) + growth_m
        for poly in shape.polygons():
            near = np.zeros(len(points), dtype=bool)
            for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
                near |= _segment_distances(points, a, b) < growth_m
            hit |= near | inside_polygon(points, poly)
    return hit


# ------------------------------------------------------------------------------ feet, jerk
def foot_skate_flags(
    feet: np.ndarray,
    rest_heights: np.ndarray,
    fps: float,
    height_m: float = SKATE_HEIGHT_M,
    speed_mps: float = SKATE_SPEED_MPS,
) -> np.ndarray:
    """(T - 1, F) bool, GMD-style foot skate per foot-frame: the foot joint is within
    `height_m` of the floor above its rest height and moves horizontally faster than
    `speed_mps`.

    feet: (T, F, 3) world positions of the foot joints (ankles and toes); rest_heights: (F,)
    each joint's height when planted, metres. The speed of frame t is |x[t+1] - x[t]| * fps
    over the ground.
    """
    feet = np.asarray(feet, dtype=np.float64)
    if feet.ndim != 3 or feet.shape[-1] != 3 or np.shape(rest_heights) != (feet.shape[1],):
        raise ValueError(f"feet (T, F, 3) and rest_heights (F,) expected, got {feet.shape}, {np.shape(rest_heights)}")
    if len(feet) < 2:
        return np.zeros((0, feet.shape[1]), dtype=bool)
    speed = ground_distances(feet[1:, :, [0, 2]], feet[:-1, :, [0, 2]]) * fps  # (T-1, F)
    low = feet[:-1, :, 1] - np.asarray(rest_heights, dtype=np.float64) < height_m
    return low & (speed > speed_mps)


def foot_skate_ratio(feet: np.ndarray, rest_heights: np.ndarray, fps: float) -> float:
    """Share of foot-frames that skate (foot_skate_flags); 0 for fewer than two frames."""
    flags = foot_skate_flags(feet, rest_heights, fps)
    return float(flags.mean()) if flags.size else 0.0


def frame_jerk(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T - 3,) per-frame jerk, m/s^3: mean over joints of |d^3 x / dt^3| of world positions
    (T, J, 3), third forward differences (frames t..t+3 give value t)."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[-1] != 3:
        raise ValueError(f"positions must be (T, J, 3), got {positions.shape}")
    if len(positions) < 4:
        return np.zeros(0)
    d3 = np.diff(positions, n=3, axis=0) * fps**3
    return np.linalg.norm(d3, axis=-1).mean(axis=-1)


JUNCTION_BEFORE = 8  # jerk stencils this many frames before a junction's first new frame ...
JUNCTION_AFTER = 12  # ... to this many after: a 10-frame transition around it, a 14-frame one after it


def junction_stencils(junctions: np.ndarray, nvalues: int) -> np.ndarray:
    """(nvalues,) bool: the frame_jerk values (value i covers frames i..i+3) from
    JUNCTION_BEFORE frames before each junction frame (the first frame of a clip that does not
    continue the one before) to JUNCTION_AFTER after it, where the transitions are."""
    mask = np.zeros(nvalues, dtype=bool)
    for frame in np.asarray(junctions, dtype=np.int64).reshape(-1):
        mask[max(0, frame - JUNCTION_BEFORE) : max(0, frame + JUNCTION_AFTER)] = True
    return mask


def percentile_or_nan(values: np.ndarray, q: float) -> float:
    values = np.asarray(values, dtype=np.float64)
    return float(np.percentile(values, q)) if values.size else float("nan")


def jerk_summary(jerk: np.ndarray) -> dict[str, float]:
    """median, p99 and p99 / median of per-frame jerk values, m/s^3."""
    median = percentile_or_nan(jerk, 50)
    p99 = percentile_or_nan(jerk, 99)
    return {"median": median, "p99": p99, "p99_over_median": p99 / median if median > 0 else float("nan")}
