"""Resampling motion to another frame rate (positions linearly, rotations by slerp)."""

from __future__ import annotations

import numpy as np

from motioncore.rotations import quat_slerp
from motioncore.skeleton import Motion


def resample_times(nframes: int, fps_in: float, fps_out: float) -> np.ndarray:
    """Fractional source-frame indices of the output frames covering the same duration."""
    if nframes < 1 or fps_in <= 0 or fps_out <= 0:
        raise ValueError(f"need nframes >= 1 and positive rates, got {nframes}, {fps_in}, {fps_out}")
    duration = (nframes - 1) / fps_in
    nout = int(np.floor(duration * fps_out + 1e-6)) + 1
    return np.arange(nout) * (fps_in / fps_out)


def resample_motion(motion: Motion, fps_out: float) -> Motion:
    """A new Motion at fps_out; unchanged (same arrays) when the rates already agree."""
    if abs(motion.fps - fps_out) < 1e-6 * fps_out:
        return motion
    t = resample_times(motion.nframes, motion.fps, fps_out)
    i0 = np.minimum(np.floor(t).astype(int), motion.nframes - 1)
    i1 = np.minimum(i0 + 1, motion.nframes - 1)
    w = (t - i0)[:, None]
    root = (1.0 - w) * motion.root_positions[i0] + w * motion.root_positions[i1]
    rot = quat_slerp(motion.rotations[i0], motion.rotations[i1], np.broadcast_to(w, (len(t), motion.skeleton.njoints)))
    return Motion(motion.skeleton, rot, root, fps=fps_out)
