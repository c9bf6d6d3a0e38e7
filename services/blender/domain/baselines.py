"""Classical transition baselines: zero velocity, linear + slerp, inertialization.

Every function fills n missing frames between the context (past frames) and the target
(frames of the next clip), in any common world frame:
    context_rot (..., C, J, 4), context_root (..., C, 3)   local quats, root metres
    target_rot  (..., G, J, 4), target_root  (..., G, 3)
    -> (rot (..., n, J, 4), root (..., n, 3))
Frame times: the last context frame is tau = 0, missing frames tau = 1..n, the first target
frame tau = n + 1 (30 fps).
"""

from __future__ import annotations

import numpy as np

from motioncore.rotations import (
    axis_angle_to_quat,
    quat_conjugate,
    quat_mul,
    quat_normalize,
    quat_slerp,
    quat_to_axis_angle,
)
from services.blender.domain.transition_methods import closed_form


def _check(context_rot: np.ndarray, target_rot: np.ndarray, nmissing: int) -> None:
    if nmissing < 1:
        raise ValueError(f"a transition needs at least 1 missing frame, got {nmissing}")
    if context_rot.shape[-3] < 1:
        raise ValueError("need at least one context frame")
    if target_rot.shape[-3] < 1:
        raise ValueError("need at least one target frame")


@closed_form("zero_velocity")
def zero_velocity(
    context_rot: np.ndarray, context_root: np.ndarray, target_rot: np.ndarray, target_root: np.ndarray,
    nmissing: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Hold the last context pose for every missing frame (then jump to the target)."""
    _check(context_rot, target_rot, nmissing)
    rot = np.repeat(np.asarray(context_rot)[..., -1:, :, :], nmissing, axis=-3)
    root = np.repeat(np.asarray(context_root)[..., -1:, :], nmissing, axis=-2)
    return rot.astype(np.float64), root.astype(np.float64)


@closed_form("interpolation")
def interpolation(
    context_rot: np.ndarray, context_root: np.ndarray, target_rot: np.ndarray, target_root: np.ndarray,
    nmissing: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Linear root and slerp of every local rotation from the last context frame to the first
    target frame, at t = tau / (n + 1)."""
    _check(context_rot, target_rot, nmissing)
    t = np.arange(1, nmissing + 1, dtype=np.float64) / (nmissing + 1)  # (n,)
    a_rot = np.asarray(context_rot, dtype=np.float64)[..., -1:, :, :]  # (..., 1, J, 4)
    b_rot = np.asarray(target_rot, dtype=np.float64)[..., :1, :, :]
    a_root = np.asarray(context_root, dtype=np.float64)[..., -1:, :]
    b_root = np.asarray(target_root, dtype=np.float64)[..., :1, :]
    root = a_root + (b_root - a_root) * t[:, None]
    rot = quat_slerp(a_rot, b_rot, np.broadcast_to(t[:, None], a_rot.shape[:-3] + (nmissing, a_rot.shape[-2])))
    return rot, root


def quintic_decay(x0: np.ndarray, v0: np.ndarray, t1: float, taus: np.ndarray) -> np.ndarray:
    """Bollo's inertialization polynomial (GDC 2018) for offsets of magnitude x0 >= 0 (...)
    moving at v0 (...) per frame, reaching 0 with zero velocity and acceleration at t1.

    v0 > 0 (moving away) is clamped to 0; t1 is shortened to -5 x0 / v0 when that is sooner, so
    the offset never overshoots. Returns x(tau) of shape (..., len(taus)); 0 after t1.
    """
    x0 = np.asarray(x0, dtype=np.float64)
    v0 = np.minimum(np.asarray(v0, dtype=np.float64), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_stop = np.where(v0 < 0, -5.0 * x0 / np.where(v0 < 0, v0, -1.0), np.inf)
    t_end = np.maximum(np.minimum(float(t1), t_stop), 1e-6)  # per offset (...): t1, or sooner (no overshoot)
    a0 = np.maximum(0.0, (-8.0 * v0 * t_end - 20.0 * x0) / t_end**2)
    A = -(a0 * t_end**2 + 6.0 * v0 * t_end + 12.0 * x0) / (2.0 * t_end**5)
    B = (3.0 * a0 * t_end**2 + 16.0 * v0 * t_end + 30.0 * x0) / (2.0 * t_end**4)
    C = -(3.0 * a0 * t_end**2 + 12.0 * v0 * t_end + 20.0 * x0) / (2.0 * t_end**3)
    t = np.asarray(taus, dtype=np.float64)
    tt = np.minimum(t, t_end[..., None])
    x = (
        (((A[..., None] * tt + B[..., None]) * tt + C[..., None]) * tt + 0.5 * a0[..., None]) * tt + v0[..., None]
    ) * tt + x0[..., None]
    return np.where(t >= t_end[..., None], 0.0, x)


def _decay_vectors(off_prev: np.ndarray, off_now: np.ndarray, t1: float, taus: np.ndarray) -> np.ndarray:
    """Decay vector offsets (..., K) along their own direction: (..., n, K)."""
    x0 = np.linalg.norm(off_now, axis=-1)
    direction = off_now / np.maximum(x0, 1e-12)[..., None]
    v0 = np.sum((off_now - off_prev) * direction, axis=-1)
    x = quintic_decay(x0, v0, t1, taus)  # (..., n)
    return x[..., None] * direction[..., None, :]


# seamed: inertialization's point is to meet its context smoothly; on its own it is C1 at the
# start and holds the target pose (C0) at the end. The two above stay the paper's closed-form
# references, C0 at their seams by definition.
@closed_form("inertialization", seamed=True)
def inertialization(
    context_rot: np.ndarray, context_root: np.ndarray, target_rot: np.ndarray, target_root: np.ndarray,
    nmissing: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Switch to the destination at the last context frame and decay the offset (Bollo 2018).

    Destination during the gap: the first target pose, held, with its root moving at the
    target's root velocity (from the first two target frames; still when only one is given),
    so the result lands exactly on the target. Offsets: root position per frame, and each joint's
    rotation offset q_src * q_dst^-1 as an axis-angle vector, decayed along its direction with
    the initial velocity taken from the last two context frames.
    """
    _check(context_rot, target_rot, nmissing)
    c_rot = np.asarray(context_rot, dtype=np.float64)
    c_root = np.asarray(context_root, dtype=np.float64)
    g_rot = np.asarray(target_rot, dtype=np.float64)
    g_root = np.asarray(target_root, dtype=np.float64)
    t1 = float(nmissing + 1)
    taus = np.arange(1, nmissing + 1, dtype=np.float64)
    root_vel = g_root[..., 1, :] - g_root[..., 0, :] if g_root.shape[-2] > 1 else np.zeros_like(g_root[..., 0, :])

    # destination root at frame tau: the target's root moving at its own velocity
    def dest_root(tau: np.ndarray) -> np.ndarray:
        return g_root[..., None, 0, :] + root_vel[..., None, :] * (np.asarray(tau, dtype=np.float64)[:, None] - t1)

    has_prev = c_rot.shape[-3] > 1
    src_prev = c_root[..., -2, :] if has_prev else c_root[..., -1, :]
    off_now = c_root[..., -1, :] - dest_root(np.array([0.0]))[..., 0, :]
    off_prev = src_prev - dest_root(np.array([-1.0 if has_prev else 0.0]))[..., 0, :]
    root = dest_root(taus) + _decay_vectors(off_prev, off_now, t1, taus)

    dest_q = g_rot[..., 0, :, :]  # (..., J, 4)
    q_now = c_rot[..., -1, :, :]
    q_prev = c_rot[..., -2, :, :] if has_prev else q_now
    aa_now = quat_to_axis_angle(quat_mul(q_now, quat_conjugate(dest_q)))  # (..., J, 3)
    aa_prev = quat_to_axis_angle(quat_mul(q_prev, quat_conjugate(dest_q)))
    decayed = _decay_vectors(aa_prev, aa_now, t1, taus)  # (..., J, n, 3)
    decayed = np.moveaxis(decayed, -2, -3)  # (..., n, J, 3)
    rot = quat_normalize(quat_mul(axis_angle_to_quat(decayed), dest_q[..., None, :, :]))
    return rot, root
