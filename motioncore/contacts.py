"""Foot contact detection.

A foot joint is in contact on a frame when it is both low and slow:
    height (world y, metres) < height_threshold_m   and   speed < speed_threshold_mps.
Defaults suit a human in metres captured on a floor at y = 0: an ankle's centre rests about
0.08-0.12 m above the floor and a toe's about 0.02-0.05 m, so 0.15 m / 0.08 m admit standing
feet and reject swinging ones; 0.6 m/s is well below a swinging foot's speed (2-4 m/s when
walking) yet tolerates mocap jitter. Speeds are central differences at the motion's rate.
"""

from __future__ import annotations

import numpy as np

DEFAULT_SPEED_THRESHOLD_MPS = 0.6
ANKLE_HEIGHT_THRESHOLD_M = 0.15
TOE_HEIGHT_THRESHOLD_M = 0.08


def joint_speeds(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T, K, 3) positions -> (T, K) speeds in m/s (central differences, one-sided at the ends)."""
    positions = np.asarray(positions, dtype=float)
    if positions.shape[0] < 2:
        return np.zeros(positions.shape[:-1])
    velocity = np.gradient(positions, axis=0) * fps
    return np.linalg.norm(velocity, axis=-1)


def foot_contacts(
    positions: np.ndarray,
    fps: float,
    height_thresholds_m: np.ndarray,
    speed_threshold_mps: float = DEFAULT_SPEED_THRESHOLD_MPS,
) -> np.ndarray:
    """Contacts (T, K) bool for foot joints positions (T, K, 3) with per-joint height thresholds (K,)."""
    positions = np.asarray(positions, dtype=float)
    heights = positions[..., 1]
    low = heights < np.asarray(height_thresholds_m, dtype=float)[None, :]
    slow = joint_speeds(positions, fps) < speed_threshold_mps
    return low & slow


def foot_sliding(positions: np.ndarray, contacts: np.ndarray, fps: float) -> float:
    """Mean horizontal speed (m/s) of foot joints (T, K, 3) over frames where contacts (T, K) hold."""
    positions = np.asarray(positions, dtype=float)
    if positions.shape[0] < 2 or not np.any(contacts):
        return 0.0
    ground_velocity = np.gradient(positions[..., [0, 2]], axis=0) * fps
    speed = np.linalg.norm(ground_velocity, axis=-1)
    return float(speed[np.asarray(contacts, dtype=bool)].mean())
