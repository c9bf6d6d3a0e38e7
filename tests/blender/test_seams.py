"""Seam correction: the generated frames continue the context and lead into the target."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import axis_rotation_quat, quat_angle_between, quat_normalize
from services.blender.domain.seams import correct_seams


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


def test_edges_meet_the_extrapolated_context_and_target():
    rng = np.random.default_rng(0)
    ctx_root, tgt_root = line(10, 0), line(2, 30)
    ctx_rot, tgt_rot = turning(10, 0), turning(2, 30)
    gen_root = rng.normal(size=(20, 3))
    gen_rot = quat_normalize(rng.normal(size=(20, 3, 4)))
    rot, root = correct_seams(gen_rot, gen_root, ctx_rot, ctx_root, tgt_rot, tgt_root)
    assert np.allclose(root[0], line(1, 10)[0]) and np.allclose(root[-1], line(1, 29)[0])
    assert np.allclose(quat_angle_between(rot[0], turning(1, 10)[0]), 0.0, atol=1e-6)
    assert np.allclose(quat_angle_between(rot[-1], turning(1, 29)[0]), 0.0, atol=1e-6)
    # the inputs are not touched
    assert gen_root.shape == (20, 3) and not np.allclose(gen_root[0], root[0])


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
