"""Seam correction: make a generated transition continue its context and reach its target.

The network is trained and scored on the missing frames only, so nothing asks its first frame
to continue the last context frame, nor its last frame to lead into the target: in the
pipeline that shows as a pop at both edges of every transition (on a walk cut into 15-frame
picks, mean joint jerk 448 m/s^3 with pmt against 180 in the captured motion). We remove the
two edge offsets and spread them over the transition, as offset-based in-betweening does:

    expected first = last context frame advanced by the context's last velocity
    expected last  = first target frame moved back by the target's first velocity
    out[i] = gen[i] + (1 - w_i) * (expected first - gen[0]) + w_i * (expected last - gen[-1])

with w_i = i / (n - 1) (for n = 1 the two offsets are averaged). Rotations do the same with
per-joint quaternion offsets applied by slerp from the identity. Pure numpy, no mutation.
"""

from __future__ import annotations

import numpy as np

from motioncore.rotations import quat_conjugate, quat_identity, quat_mul, quat_normalize, quat_slerp


def _expected_edges(context: np.ndarray, target: np.ndarray, rotations: bool) -> tuple[np.ndarray, np.ndarray]:
    """(expected first generated frame, expected last) from context and target frames.

    rotations: context (..., C, J, 4), target (..., G, J, 4) -> two (..., J, 4);
    otherwise context (..., C, 3), target (..., G, 3) -> two (..., 3).
    """
    axis = -3 if rotations else -2
    ncontext, ntarget = context.shape[axis], target.shape[axis]
    last, before = np.take(context, -1, axis), np.take(context, -2 if ncontext > 1 else -1, axis)
    first, after = np.take(target, 0, axis), np.take(target, 1 if ntarget > 1 else 0, axis)
    if not rotations:
        return last + (last - before), first - (after - first)
    step_in = quat_mul(quat_conjugate(before), last)  # body-local step of the last context frame
    step_out = quat_mul(quat_conjugate(first), after)
    return quat_normalize(quat_mul(last, step_in)), quat_normalize(quat_mul(first, quat_conjugate(step_out)))


def correct_seams(
    generated_rot: np.ndarray,
    generated_root: np.ndarray,
    context_rot: np.ndarray,
    context_root: np.ndarray,
    target_rot: np.ndarray,
    target_root: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Generated frames (rot (..., n, J, 4), root (..., n, 3)) with the edge offsets spread over them.

    context_*: (..., C, J, 4) / (..., C, 3) frames before the transition; target_*: (..., G, J, 4)
    / (..., G, 3) after. Leading axes (a batch of same-length transitions) are shared by all six.
    """
    generated_root = np.asarray(generated_root, float)
    n = generated_root.shape[-2] if generated_root.ndim >= 2 else 0
    if generated_rot.shape[:-2] != generated_root.shape[:-1] or n == 0:
        raise ValueError(f"generated rotations {generated_rot.shape} and root {generated_root.shape} disagree")
    w = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])  # (n,)
    start_root, end_root = _expected_edges(np.asarray(context_root, float), np.asarray(target_root, float), False)
    root = (
        generated_root
        + (1.0 - w)[:, None] * (start_root - generated_root[..., 0, :])[..., None, :]
        + w[:, None] * (end_root - generated_root[..., -1, :])[..., None, :]
    )
    gen = quat_normalize(np.asarray(generated_rot, float))
    start_rot, end_rot = _expected_edges(np.asarray(context_rot, float), np.asarray(target_rot, float), True)
    # offsets in the parent frame: q_expected = off * q_generated  =>  off = q_expected * q_generated^-1
    off_start = quat_mul(start_rot, quat_conjugate(gen[..., 0, :, :]))[..., None, :, :]
    off_end = quat_mul(end_rot, quat_conjugate(gen[..., -1, :, :]))[..., None, :, :]
    ident = np.broadcast_to(quat_identity(()), gen.shape)
    a = quat_slerp(ident, np.broadcast_to(off_start, gen.shape), (1.0 - w)[:, None])  # t (n, 1) per frame
    b = quat_slerp(ident, np.broadcast_to(off_end, gen.shape), w[:, None])
    rot = quat_normalize(quat_mul(b, quat_mul(a, gen)))
    return rot, root
