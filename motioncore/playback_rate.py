"""Playing captured frames faster or slower: a clip resampled in time at a playback rate.

At rate r, output frame k shows the clip at source time k * r frames (r > 1 plays faster,
r < 1 slower): joint rotations are slerped between the two neighbouring source frames
(motioncore.rotations.quat_slerp), positions and ground origins interpolated linearly, and
facings along the shorter arc. The first output frame is source frame 0; a span of m source
frames plays in about m / r output frames, with the same sequence of poses (so the same foot
contacts, each lasting 1 / r as long).
"""

from __future__ import annotations

import numpy as np

from motioncore.character import wrap_angle_deg
from motioncore.rotations import quat_slerp


def playback_times(nframes: int, rate: float) -> np.ndarray:
    """(nframes,) source times (fractional frame indices) of the output frames: k * rate."""
    if nframes < 1 or not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"playback needs nframes >= 1 and a positive rate, got {nframes} and {rate}")
    return np.arange(nframes) * float(rate)


def played_frames(available: int, rate: float) -> int:
    """How many output frames a span of `available` source frames plays at `rate` without
    reading past its last frame: the largest n with (n - 1) * rate <= available - 1."""
    if available < 1 or not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"playback needs >= 1 source frames and a positive rate, got {available} and {rate}")
    return int(np.floor((available - 1) / rate + 1e-9)) + 1


def _neighbours(times: np.ndarray, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i0, i1, w): the source frames either side of each time and the weight of i1."""
    times = np.asarray(times, dtype=float)
    if length < 1 or times.ndim != 1 or (len(times) and (times.min() < -1e-9 or times.max() > length - 1 + 1e-6)):
        raise ValueError(f"source times must lie in [0, {length - 1}] of {length} frames")
    t = np.clip(times, 0.0, length - 1)
    i0 = np.minimum(np.floor(t).astype(int), max(length - 2, 0))
    i1 = np.minimum(i0 + 1, length - 1)
    return i0, i1, t - i0


def sample_positions(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """values (T, ...) per source frame (positions: linear) at `times` (n,) -> (n, ...)."""
    values = np.asarray(values, dtype=float)
    i0, i1, w = _neighbours(times, len(values))
    w = w.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - w) * values[i0] + w * values[i1]


def sample_rotations(quats: np.ndarray, times: np.ndarray) -> np.ndarray:
    """quats (T, J, 4) unit quaternions (w, x, y, z) per source frame at `times` (n,) ->
    (n, J, 4), slerped along the shorter arc."""
    quats = np.asarray(quats, dtype=float)
    if quats.ndim != 3 or quats.shape[-1] != 4:
        raise ValueError(f"rotations must be (T, J, 4), got {quats.shape}")
    i0, i1, w = _neighbours(times, len(quats))
    return quat_slerp(quats[i0], quats[i1], np.broadcast_to(w[:, None], (len(w), quats.shape[1])))


def sample_facings_deg(facing: np.ndarray, times: np.ndarray) -> np.ndarray:
    """facing (T,) degrees per source frame at `times` (n,) -> (n,) degrees, interpolated
    along the shorter arc (wrapped to (-180, 180])."""
    facing = np.asarray(facing, dtype=float)
    i0, i1, w = _neighbours(times, len(facing))
    return wrap_angle_deg(facing[i0] + w * wrap_angle_deg(facing[i1] - facing[i0]))


def retime_motion(rotations: np.ndarray, root_positions: np.ndarray, rate: float, nframes: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """A clip's (T, J, 4) rotations and (T, 3) root positions played at `rate` for `nframes`
    output frames -> ((nframes, J, 4), (nframes, 3)); (nframes - 1) * rate must be <= T - 1."""
    times = playback_times(nframes, rate)
    return sample_rotations(rotations, times), sample_positions(root_positions, times)


__all__ = [
    "playback_times", "played_frames", "retime_motion", "sample_facings_deg", "sample_positions", "sample_rotations",
]
