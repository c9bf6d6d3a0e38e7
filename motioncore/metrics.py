"""Evaluation metrics shared by every part: physics error and trajectory error.

Physics error (foot floating + penetration, metres), relative to the ground y = 0:
for each frame take the lowest foot joint relative to its rest height,
    h_t = min_k (y_{t,k} - rest_k),   k over the foot joints (ankles, toes),
where rest_k is the joint's height when planted (the median height of that joint over the
database frames whose contact label says it is on the ground; `foot_rest_heights`). A foot
above its rest height floats (h_t > 0), below it penetrates (h_t < 0); the error is the mean
over frames of floating + penetration = mean |h_t|. Frames where both feet are off the
ground by design (the flight phase of a run) count as floating, which is why a database's
own clips score above zero.

Trajectory error (metres): mean over frames of the ground distance between the target
position at time t and the hip (root) at time t, both (x, z).
"""

from __future__ import annotations

import numpy as np


def foot_rest_heights(foot_heights: np.ndarray, contacts: np.ndarray) -> np.ndarray:
    """(K,) rest heights, metres, from foot joint heights (N, K) and contact labels (N, K)."""
    foot_heights = np.asarray(foot_heights, dtype=float)
    contacts = np.asarray(contacts) > 0.5
    if foot_heights.shape != contacts.shape or foot_heights.ndim != 2:
        raise ValueError(f"foot_heights {foot_heights.shape} and contacts {contacts.shape} must both be (N, K)")
    rest = np.empty(foot_heights.shape[1])
    for k in range(foot_heights.shape[1]):
        planted = foot_heights[contacts[:, k], k]
        rest[k] = np.median(planted) if planted.size else np.min(foot_heights[:, k])
    return rest


def foot_height_offsets(foot_heights: np.ndarray, rest_heights: np.ndarray) -> np.ndarray:
    """(T,) lowest foot joint height above its rest height, metres (negative = below)."""
    foot_heights = np.asarray(foot_heights, dtype=float)
    rest_heights = np.asarray(rest_heights, dtype=float)
    if foot_heights.ndim != 2 or foot_heights.shape[1] != rest_heights.shape[0]:
        raise ValueError(f"foot_heights must be (T, K) with K={rest_heights.shape[0]}, got {foot_heights.shape}")
    return (foot_heights - rest_heights[None, :]).min(axis=1)


def physics_error(foot_heights: np.ndarray, rest_heights: np.ndarray) -> dict[str, float]:
    """{"floating_m", "penetration_m", "physics_error_m"}: means over frames (T, K) heights."""
    h = foot_height_offsets(foot_heights, rest_heights)
    if h.size == 0:
        return {"floating_m": 0.0, "penetration_m": 0.0, "physics_error_m": 0.0}
    floating = float(np.maximum(h, 0.0).mean())
    penetration = float(np.maximum(-h, 0.0).mean())
    return {"floating_m": floating, "penetration_m": penetration, "physics_error_m": floating + penetration}


def trajectory_error(target_xz: np.ndarray, hip_xz: np.ndarray) -> float:
    """Mean ground distance (metres) between targets (T, 2) and hip positions (T, 2)."""
    target_xz = np.asarray(target_xz, dtype=float)
    hip_xz = np.asarray(hip_xz, dtype=float)
    if target_xz.shape != hip_xz.shape or target_xz.ndim != 2 or target_xz.shape[1] != 2:
        raise ValueError(f"target {target_xz.shape} and hip {hip_xz.shape} must both be (T, 2)")
    return float(np.linalg.norm(target_xz - hip_xz, axis=1).mean())
