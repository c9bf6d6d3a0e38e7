"""Jerk-limited smoothing of a learned transition, its real neighbours held fixed.

Between clips of different takes (a story's junctions: other poses, other foot phases than the
windows the network was trained on) the learned transition jitters from frame to frame: on the
wide validation stories its stencils were up to 2x jerkier than inertialization's, even after
the seam correction. This pass replaces the n generated frames x by the minimiser of

    sum_t |x_t - g_t|^2 + weight * sum_s |third difference of [c_{-2..0}, x_1..x_n, t_1..t_3]_s|^2

over every stencil s that touches a generated frame, with the context's last three frames c and
the target's first three t fixed (a Whittaker smoother of the third order). It is linear: for
a transition of n frames x = M g + N_c c + N_t t with (n, n), (n, 3), (n, 3) matrices that
depend on n alone. What it keeps: a sequence whose third difference is zero everywhere (any
quadratic in time through the fixed frames) is returned unchanged, so the C2 joins the seam
correction made stay joined; what it removes: frame-to-frame wiggles, whose third difference
is large (weight 1 halves a wave of period 6 frames, keeps one of period 15 within 1 %).

The root's height is smoothed, its ground position (x, z) kept as generated: the ground path
is where the story's arrivals are measured, and smoothing it moved them by 2-3 mm on the
validation stories for little jerk. Each joint's local rotations are smoothed in the tangent
space of that joint's middle generated rotation (axis-angle offsets, out = exp(y) * ref),
except where a joint turns more than MAX_TANGENT_RAD within the window (the linearisation
would bend it): those keep the generated rotations.
Pure numpy, no mutation; leading axes are a batch of same-length transitions.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from motioncore.rotations import axis_angle_to_quat, quat_conjugate, quat_mul, quat_normalize, quat_to_axis_angle

SMOOTHING_WEIGHT = 1.0  # weight of the squared third differences (per frame^3); tuned, README
EDGE_FRAMES = 3  # real frames held fixed on each side (one stencil's reach)
MAX_TANGENT_RAD = 2.5  # a joint turning further than this from its middle rotation is left as generated


@lru_cache(maxsize=256)
def smoothing_operator(n: int, before: int, after: int, weight: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M (n, n), N_before (n, before), N_after (n, after)): the smoothed frames of n generated
    ones g between `before` and `after` fixed frames are M g + N_before b + N_after a."""
    if n < 1 or before < 0 or after < 0 or weight < 0:
        raise ValueError(f"need n >= 1, before, after >= 0 and weight >= 0, got {n}, {before}, {after}, {weight}")
    total = before + n + after
    if total < 4:
        return np.eye(n), np.zeros((n, before)), np.zeros((n, after))
    diff = np.zeros((total - 3, total))
    for i in range(total - 3):
        diff[i, i : i + 4] = (-1.0, 3.0, -3.0, 1.0)
    mid = diff[:, before : before + n]
    inverse = np.linalg.inv(np.eye(n) + weight * mid.T @ mid)
    m = inverse  # the normal equations (I + w A^T A) x = g - w A^T B [b; a]
    n_before = -weight * inverse @ mid.T @ diff[:, :before]
    n_after = -weight * inverse @ mid.T @ diff[:, before + n :]
    for a in (m, n_before, n_after):
        a.setflags(write=False)
    return m, n_before, n_after


def _apply(ops: tuple[np.ndarray, np.ndarray, np.ndarray], g: np.ndarray, b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """ops applied along the frame axis -2 of g (..., n, D), b (..., before, D), a (..., after, D)."""
    m, n_before, n_after = ops
    return m @ g + n_before @ b + n_after @ a


def smooth_transition(
    generated_rot: np.ndarray,
    generated_root: np.ndarray,
    context_rot: np.ndarray,
    context_root: np.ndarray,
    target_rot: np.ndarray,
    target_root: np.ndarray,
    weight: float = SMOOTHING_WEIGHT,
) -> tuple[np.ndarray, np.ndarray]:
    """Generated frames (rot (..., n, J, 4), root (..., n, 3)) smoothed between the last
    EDGE_FRAMES context frames (..., C, J, 4) / (..., C, 3) and the first EDGE_FRAMES target
    frames (..., G, J, 4) / (..., G, 3) (fewer when fewer are given). weight 0: unchanged."""
    generated_root = np.asarray(generated_root, dtype=np.float64)
    gen = np.asarray(generated_rot, dtype=np.float64)
    n = generated_root.shape[-2]
    if gen.shape[:-2] != generated_root.shape[:-1] or n == 0:
        raise ValueError(f"generated rotations {gen.shape} and root {generated_root.shape} disagree")
    if weight == 0:
        return gen, generated_root
    before = min(EDGE_FRAMES, np.shape(context_root)[-2])
    after = min(EDGE_FRAMES, np.shape(target_root)[-2])
    c_rot = np.asarray(context_rot, dtype=np.float64)
    c_rot = c_rot[..., c_rot.shape[-3] - before :, :, :]
    c_root = np.asarray(context_root, dtype=np.float64)
    c_root = c_root[..., c_root.shape[-2] - before :, :]
    t_rot = np.asarray(target_rot, dtype=np.float64)[..., :after, :, :]
    t_root = np.asarray(target_root, dtype=np.float64)[..., :after, :]
    ops = smoothing_operator(n, before, after, float(weight))

    root = generated_root.copy()
    root[..., 1:2] = _apply(ops, generated_root[..., 1:2], c_root[..., 1:2], t_root[..., 1:2])

    ref = quat_normalize(gen[..., n // 2, :, :])  # (..., J, 4) each joint's middle rotation
    inv = quat_conjugate(ref)[..., None, :, :]

    def tangent(q: np.ndarray) -> np.ndarray:  # (..., k, J, 4) -> (..., k, J, 3)
        return quat_to_axis_angle(quat_mul(quat_normalize(q), inv))

    y_gen, y_before, y_after = tangent(gen), tangent(c_rot), tangent(t_rot)
    lead, joints = y_gen.shape[:-3], y_gen.shape[-2]

    def flat(y: np.ndarray) -> np.ndarray:  # (..., k, J, 3) -> (..., k, J * 3)
        return y.reshape(*y.shape[:-2], joints * 3)

    smoothed = _apply(ops, flat(y_gen), flat(y_before), flat(y_after)).reshape(*lead, n, joints, 3)
    rot = quat_normalize(quat_mul(axis_angle_to_quat(smoothed), ref[..., None, :, :]))
    reach = np.concatenate([y_before, y_gen, y_after], axis=-3)  # (..., before + n + after, J, 3)
    far = np.linalg.norm(reach, axis=-1).max(axis=-2) > MAX_TANGENT_RAD  # (..., J)
    rot = np.where(far[..., None, :, None], quat_normalize(gen), rot)
    return rot, root
