"""Reaching a stated speed from the gait: the playback rate of a locomotion step.

A segment whose story states its speed plays each step's clip at wanted / own speed, within
configured limits (matching.rate_min / rate_max), rounded so that the step's output frames
cover a whole number of clip frames: the clip then plays on from a whole frame, with no jump
in time between two steps. The frames themselves are resampled by motioncore.playback_rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motioncore.playback_rate import playback_times, played_frames, sample_facings_deg, sample_positions


@dataclass(frozen=True)
class RateLimits:
    """The rates a clip may play at (low <= 1 <= high); rates within `tolerance` of 1 play as captured."""

    low: float
    high: float
    tolerance: float


def clip_speed(origin: np.ndarray, frame: int, clip_stop: int, frames: int, fps: float) -> float | None:
    """A clip's own ground speed (m/s) from `frame` over the next `frames` (fewer at its end):
    origin (N, 2) the database's ground positions, clip_stop one past the clip's last frame.
    None at the clip's last frame."""
    ahead = min(frame + frames, clip_stop - 1)
    if ahead <= frame:
        return None
    return float(np.linalg.norm(origin[ahead] - origin[frame])) * fps / (ahead - frame)


def step_rate(wanted_mps: float, own_mps: float, limits: RateLimits) -> tuple[float, float]:
    """(rate, limited): the rate that brings a clip moving at own_mps to wanted_mps, `limited` to
    [low, high]; the first is 1 when the limited rate is within the tolerance of 1."""
    wanted = wanted_mps / own_mps
    limited = min(max(wanted, limits.low), limits.high)
    return (1.0 if abs(limited - 1.0) <= limits.tolerance else float(limited)), float(limited)


def whole_frames_rate(rate: float, n: int, limits: RateLimits) -> float:
    """The rate nearest `rate` (within the limits) at which n output frames cover a whole
    number of clip frames (1 when that number is n)."""
    if rate == 1.0 or n < 1:
        return rate
    lo, hi = math.ceil(n * limits.low - 1e-9), math.floor(n * limits.high + 1e-9)
    covered = min(max(round(n * rate), lo), hi) if lo <= hi else n
    return 1.0 if covered == n else covered / n


def step_frames_at(available: int, rate: float) -> int:
    """Output frames a step can play at `rate` from a clip frame with `available` frames to
    the clip's end (itself included), keeping the frame after the step inside the clip."""
    return played_frames(available, rate) - 1


def retimed_ground(origin: np.ndarray, facing: np.ndarray, n: int, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """A step's ground track at `rate`: origin (m, 2) metres and facing (m,) degrees of the clip
    from the step's first frame, m >= n * rate + 1 -> (n + 1, 2) and (n + 1,) at output frames
    0..n (the follower also reads the frame after the step)."""
    times = playback_times(n + 1, rate)
    span = int(np.ceil(times[-1] - 1e-9)) + 1
    return sample_positions(origin[:span], times), sample_facings_deg(facing[:span], times)


__all__ = ["RateLimits", "clip_speed", "retimed_ground", "step_frames_at", "step_rate", "whole_frames_rate"]
