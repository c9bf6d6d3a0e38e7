"""The schedule S(t) sampled: where a plan puts the character at a time, and which way it faces.

A plan (proto.v1.plan.Plan) is segments contiguous in time. Segment s starts at starts_s[s]; its
path holds ground points (x, z), metres, sampled `fps` apart from that start, with one facing
per point (degrees, 0 = +Z, 90 = +X). A standing segment (an action) stays at its first point.
S(t) is the active segment's path interpolated linearly in time and held at its ends; facings
are interpolated as unit vectors, so a turn through 180 degrees needs no wrap to be chosen.

Every reader of a plan samples it here: the scheduler (spacing a cast), retrieval (the target of
each output frame) and the gateway's metrics (the trajectory error).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from motioncore.character import angle_to_direction


def schedule_segment_index(starts_s: ArrayLike, t_s: ArrayLike) -> np.ndarray:
    """(T,) int: the segment active at each time of `t_s` (T,), seconds: the last one whose
    start (starts_s (S,), ascending, S >= 1) is at or before t; the first before any start."""
    starts = np.asarray(starts_s, dtype=np.float64)
    if starts.ndim != 1 or len(starts) == 0:
        raise ValueError(f"starts_s must be a non-empty (S,) array, got shape {starts.shape}")
    index = np.searchsorted(starts, np.asarray(t_s, dtype=np.float64), side="right") - 1
    return np.clip(index, 0, len(starts) - 1)


def _sample_times(npoints: int, start_s: float, fps: float) -> np.ndarray:
    return start_s + np.arange(npoints) / fps


def schedule_path_positions(
    path: ArrayLike, start_s: float, fps: float, t_s: ArrayLike, *, stands: bool = False
) -> np.ndarray:
    """(T, 2): one segment's ground position at each of `t_s` (T,), seconds, metres.

    path (N, 2) sampled `fps` apart from `start_s`; linear in time between samples, the end
    samples outside them; `stands` (an action): path[0] throughout."""
    points = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    if len(points) == 0:
        raise ValueError("path must hold at least one (x, z) point")
    if stands or len(points) == 1:
        return np.repeat(points[:1], len(t), axis=0)
    samples = _sample_times(len(points), start_s, fps)
    return np.stack([np.interp(t, samples, points[:, k]) for k in range(2)], axis=-1)


def schedule_path_directions(
    facing_deg: ArrayLike, start_s: float, fps: float, t_s: ArrayLike, *, stands: bool = False
) -> np.ndarray:
    """(T, 2): one segment's facing at each of `t_s` (T,) as a ground direction (x, z), the
    unit vectors of `facing_deg` (N,) interpolated like the positions (so not of unit length
    between samples; motioncore.character.direction_to_angle_deg reads it as an angle)."""
    facing = np.asarray(facing_deg, dtype=np.float64).reshape(-1)
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    if len(facing) == 0:
        raise ValueError("facing_deg must hold at least one angle")
    if stands or len(facing) == 1:
        return np.repeat(angle_to_direction(facing[:1]), len(t), axis=0)
    dirs = angle_to_direction(facing)
    samples = _sample_times(len(facing), start_s, fps)
    return np.stack([np.interp(t, samples, dirs[:, k]) for k in range(2)], axis=-1)


def schedule_positions(
    starts_s: Sequence[float], paths: Sequence[ArrayLike], stands: Sequence[bool], fps: float, t_s: ArrayLike
) -> np.ndarray:
    """(T, 2): S(t) at each of `t_s` (T,), seconds: the active segment's position
    (`schedule_segment_index`, `schedule_path_positions`); one path and one `stands` per start."""
    if not len(starts_s) == len(paths) == len(stands):
        raise ValueError(f"one path and one stands flag per segment: {len(starts_s)} starts, "
                         f"{len(paths)} paths, {len(stands)} flags")
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    index = schedule_segment_index(starts_s, t)
    out = np.empty((len(t), 2))
    for i in np.unique(index):
        at = index == i
        out[at] = schedule_path_positions(paths[i], starts_s[i], fps, t[at], stands=bool(stands[i]))
    return out


__all__ = ["schedule_path_directions", "schedule_path_positions", "schedule_positions", "schedule_segment_index"]
