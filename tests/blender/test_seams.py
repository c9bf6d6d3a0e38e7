"""Seam correction: the generated frames continue the context and lead into the target, C2."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import axis_rotation_quat, quat_angle_between, quat_mul, quat_normalize
from services.blender.domain.seams import correct_seams, quintic_hermite


def line(n: int, start: int, speed: float = 0.03) -> np.ndarray:
    t = np.arange(start, start + n, dtype=float)
    return np.stack([speed * t, np.full(n, 0.9), np.zeros(n)], axis=-1)


def turning(n: int, start: int, joints: int = 3) -> np.ndarray:
    angles = 0.05 * np.arange(start, start + n, dtype=float)
    q = axis_rotation_quat("Y", angles)  # (n, 4)
    return np.repeat(q[:, None, :], joints, axis=1)


def test_constant_velocity_motion_is_restored_exactly_from_offset_frames():
    # context frames 0-9, 6 missing frames 10-15, target 16-17; the "network" got every frame
    # right but shifted by a constant offset and a constant rotation
    ctx_root, tgt_root, truth_root = line(10, 0), line(2, 16), line(6, 10)
    ctx_rot, tgt_rot, truth_rot = turning(10, 0), turning(2, 16), turning(6, 10)
    wrong_root = truth_root + np.array([0.2, -0.05, 0.1])
    wrong_rot = quat_normalize(turning(6, 14))  # 4 frames ahead: a constant rotation offset
    rot, root = correct_seams(wrong_rot, wrong_root, ctx_rot, ctx_root, tgt_rot, tgt_root)
    assert np.allclose(root, truth_root, atol=1e-9)
    assert np.allclose(quat_angle_between(rot, truth_rot), 0.0, atol=1e-6)


def _sway(n: int, start: int, joints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Smooth captured-like motion: root on a curve, joints swinging about Y and X."""
    t = np.arange(start, start + n, dtype=float) / 30.0
    root = np.stack([1.2 * t, 0.9 + 0.03 * np.sin(6 * t), 0.3 * np.sin(2 * t)], axis=-1)
    q = quat_mul(axis_rotation_quat("Y", 0.6 * np.sin(3 * t)), axis_rotation_quat("X", 0.3 * np.cos(4 * t)))
    return np.repeat(q[:, None, :], joints, axis=1), root


def _third_differences(ctx, gen, tgt) -> np.ndarray:  # (T, 3) pieces
    return np.linalg.norm(np.diff(np.concatenate([ctx, gen, tgt]), n=3, axis=0), axis=-1)


def test_seams_are_continuous_in_position_velocity_and_acceleration():
    # a "network" that got the motion's shape but drifted: off by an offset growing across
    # the transition, and by a tilting rotation
    ctx_rot, ctx_root = _sway(10, 0)
    truth_rot, truth_root = _sway(20, 10)
    tgt_rot, tgt_root = _sway(3, 30)
    ramp = np.linspace(0.0, 1.0, 20)[:, None]
    gen_root = truth_root + np.array([0.05, -0.02, 0.04]) + ramp * np.array([0.1, 0.0, -0.08])
    tilt = axis_rotation_quat("Z", 0.1 + 0.2 * ramp[:, 0])[:, None, :]
    gen_rot = quat_mul(tilt, truth_rot)
    rot, root = correct_seams(gen_rot, gen_root, ctx_rot, ctx_root, tgt_rot, tgt_root)
    smooth = _third_differences(ctx_root, truth_root, tgt_root).max()
    raw = _third_differences(ctx_root, gen_root, tgt_root)
    fixed = _third_differences(ctx_root, root, tgt_root)
    assert raw.max() > 100 * smooth  # the offsets pop at both seams
    assert fixed.max() < raw.max() / 40  # corrected: the velocity error fades over a few frames
    # a constant offset is removed without a trace of jerk
    _, shifted = correct_seams(truth_rot, truth_root + 0.05, ctx_rot, ctx_root, tgt_rot, tgt_root)
    _, unshifted = correct_seams(truth_rot, truth_root, ctx_rot, ctx_root, tgt_rot, tgt_root)
    assert np.allclose(shifted, unshifted) and _third_differences(ctx_root, unshifted, tgt_root).max() < 2 * smooth
    # rotations: the joint's angle from the first context frame, as a signal
    angle = quat_angle_between(np.concatenate([ctx_rot, rot, tgt_rot])[:, 0], ctx_rot[:1, 0])
    truth_angle = quat_angle_between(np.concatenate([ctx_rot, truth_rot, tgt_rot])[:, 0], ctx_rot[:1, 0])
    assert np.abs(np.diff(angle, n=3)).max() < 3 * np.abs(np.diff(truth_angle, n=3)).max()
    # in the middle, the generated shape is kept (no pulling toward a straight line)
    assert np.allclose(np.diff(root[8:12], axis=0), np.diff(gen_root[8:12], axis=0), atol=0.01)


def test_the_end_seam_needs_three_target_frames_for_its_acceleration():
    ctx_rot, ctx_root = _sway(10, 0)
    truth_rot, truth_root = _sway(12, 10)
    tgt_rot, tgt_root = _sway(3, 22)
    gen_root = truth_root + np.linspace(0.0, 0.1, 12)[:, None] ** 2  # wrong curvature at the end
    jumps = []
    for g in (3, 2):
        _, root = correct_seams(truth_rot, gen_root, ctx_rot, ctx_root, tgt_rot[:g], tgt_root[:g])
        jumps.append(_third_differences(root[-4:], tgt_root, np.zeros((0, 3))).max())
    assert jumps[0] < 0.6 * jumps[1]


def test_quintic_hermite_basis_end_conditions():
    s = np.linspace(0.0, 1.0, 11)
    polys = [np.poly1d(np.polyfit(s, h, 5)) for h in quintic_hermite(s)]  # exact: they are quintics
    expected = {  # (value, slope, curvature) at s = 0 and at s = 1
        0: ((1, 0, 0), (0, 0, 0)),
        1: ((0, 1, 0), (0, 0, 0)),
        2: ((0, 0, 1), (0, 0, 0)),
        3: ((0, 0, 0), (0, 0, 1)),
        4: ((0, 0, 0), (0, 1, 0)),
        5: ((0, 0, 0), (1, 0, 0)),
    }
    for i, (at0, at1) in expected.items():
        p = polys[i]
        assert np.allclose([p(0), p.deriv(1)(0), p.deriv(2)(0)], at0, atol=1e-8), i
        assert np.allclose([p(1), p.deriv(1)(1), p.deriv(2)(1)], at1, atol=1e-8), i


def test_mismatched_shapes_are_rejected():
    with pytest.raises(ValueError, match="disagree"):
        correct_seams(np.zeros((3, 2, 4)), np.zeros((4, 3)), turning(2, 0, 2), line(2, 0), turning(2, 5, 2), line(2, 5))


def test_a_batch_of_transitions_is_corrected_as_each_one_alone():
    rng = np.random.default_rng(1)
    batch = []
    for b in range(4):
        batch.append(
            (
                quat_normalize(rng.normal(size=(7, 3, 4))),
                rng.normal(size=(7, 3)),
                turning(10, b),
                line(10, b, 0.01 * (b + 1)),
                turning(2, 17 + b),
                line(2, 17 + b),
            )
        )
    rot, root = correct_seams(*(np.stack(column) for column in zip(*batch, strict=True)))
    assert rot.shape == (4, 7, 3, 4) and root.shape == (4, 7, 3)
    for b, args in enumerate(batch):
        one_rot, one_root = correct_seams(*args)
        assert np.allclose(root[b], one_root) and np.allclose(rot[b], one_rot)
