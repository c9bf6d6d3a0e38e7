"""Jerk-limited smoothing of a learned transition between fixed real frames."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import axis_rotation_quat, quat_angle_between, quat_mul
from services.blender.domain.representation import CONTEXT_FRAMES
from services.blender.domain.smoothing import smooth_transition, smoothing_operator
from services.blender.domain.transitions import generate_transitions
from services.blender.domain.windows import Window
from tests.blender.conftest import tiny_model


def _quadratic(n: int, start: int, joints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Root and joint angles quadratic in time: zero third difference everywhere."""
    t = np.arange(start, start + n, dtype=float)
    root = np.stack([0.04 * t + 0.001 * t * t, np.full(n, 0.9), -0.02 * t], axis=-1)
    q = axis_rotation_quat("Y", 0.02 * t + 0.002 * t * t)
    return np.repeat(q[:, None, :], joints, axis=1), root


def _swing(n: int, start: int, joints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(start, start + n, dtype=float) / 30.0
    root = np.stack([1.2 * t, 0.9 + 0.03 * np.sin(6 * t), 0.3 * np.sin(2 * t)], axis=-1)
    q = quat_mul(axis_rotation_quat("Y", 0.6 * np.sin(3 * t)), axis_rotation_quat("X", 0.3 * np.cos(4 * t)))
    return np.repeat(q[:, None, :], joints, axis=1), root


def _jerk(root: np.ndarray) -> float:
    return float(np.abs(np.diff(root, n=3, axis=0)).max())


def test_the_operator_keeps_constants_and_is_the_identity_without_weight():
    m, nb, na = smoothing_operator(10, 3, 3, 1.0)
    assert m.shape == (10, 10) and nb.shape == (10, 3) and na.shape == (10, 3)
    np.testing.assert_allclose(m.sum(1) + nb.sum(1) + na.sum(1), 1.0, atol=1e-12)  # a still pose stays
    m0, nb0, na0 = smoothing_operator(10, 3, 3, 0.0)
    np.testing.assert_allclose(m0, np.eye(10))
    np.testing.assert_allclose(nb0, 0.0)
    np.testing.assert_allclose(na0, 0.0)
    with pytest.raises(ValueError):
        smoothing_operator(0, 3, 3, 1.0)


def test_motion_quadratic_in_time_is_returned_unchanged():
    # the seam correction's C2 joins continue the neighbours' quadratics: smoothing keeps them
    c_rot, c_root = _quadratic(10, 0)
    g_rot, g_root = _quadratic(8, 10)
    t_rot, t_root = _quadratic(3, 18)
    rot, root = smooth_transition(g_rot, g_root, c_rot, c_root, t_rot, t_root, weight=5.0)
    np.testing.assert_allclose(root, g_root, atol=1e-9)
    np.testing.assert_allclose(quat_angle_between(rot, g_rot), 0.0, atol=1e-6)


def test_wiggles_are_removed_and_the_motion_is_kept():
    rng = np.random.default_rng(0)
    c_rot, c_root = _swing(10, 0)
    truth_rot, truth_root = _swing(12, 10)
    t_rot, t_root = _swing(3, 22)
    noisy_root = truth_root + rng.normal(0, 0.004, truth_root.shape)
    wobble = axis_rotation_quat("Z", rng.normal(0, 0.02, 12))[:, None, :]
    noisy_rot = quat_mul(wobble, truth_rot)
    rot, root = smooth_transition(noisy_rot, noisy_root, c_rot, c_root, t_rot, t_root)
    whole = lambda mid: np.concatenate([c_root[-3:], mid, t_root])[:, 1]  # noqa: E731 - the height
    assert _jerk(whole(root)) < 0.5 * _jerk(whole(noisy_root))
    assert np.abs(root - truth_root)[:, 1].mean() < np.abs(noisy_root - truth_root)[:, 1].mean()
    np.testing.assert_array_equal(root[:, [0, 2]], noisy_root[:, [0, 2]])  # the ground path is kept
    assert quat_angle_between(rot, truth_rot).mean() < quat_angle_between(noisy_rot, truth_rot).mean()


def test_a_batch_is_smoothed_as_its_windows_one_by_one_and_far_turns_are_left_alone():
    rng = np.random.default_rng(1)
    parts = [_swing(k, s) for k, s in ((10, 0), (6, 10), (3, 16))]
    batch = [np.stack([p + rng.normal(0, 0.01, p.shape) * (i + 1) for i in range(2)]) for pair in parts for p in pair]
    c_rot, c_root, g_rot, g_root, t_rot, t_root = batch
    c_rot, g_rot, t_rot = (q / np.linalg.norm(q, axis=-1, keepdims=True) for q in (c_rot, g_rot, t_rot))
    rot, root = smooth_transition(g_rot, g_root, c_rot, c_root, t_rot, t_root)
    for i in range(2):
        r1, p1 = smooth_transition(g_rot[i], g_root[i], c_rot[i], c_root[i], t_rot[i], t_root[i])
        np.testing.assert_allclose(root[i], p1, atol=1e-12)
        np.testing.assert_allclose(rot[i], r1, atol=1e-12)
    # a joint spinning half a turn and more within the window keeps the generated rotations
    spin = axis_rotation_quat("Y", np.linspace(0.0, 4.0, 19))[:, None, :]
    c, g, t = spin[:10], spin[10:16], spin[16:]
    rot, _ = smooth_transition(g, g_root[0], c, c_root[0], t, t_root[0])
    np.testing.assert_allclose(rot, g)


def test_learned_transitions_are_smoothed_and_closed_form_ones_are_not(synth_db, monkeypatch):
    import services.blender.domain.transitions as transitions

    calls: list[int] = []

    def spy(rot, root, *rest):
        calls.append(root.shape[-2])
        return smooth_transition(rot, root, *rest)

    monkeypatch.setattr(transitions, "smooth_transition", spy)
    motion = synth_db.clip_motion(0, 0, 30)
    rot, root = motion.rotations.astype(float), motion.root_positions.astype(float)
    c, n = CONTEXT_FRAMES, 8
    window = Window(
        rot[:c],
        root[:c],
        np.zeros((c, 4)),
        rot[c + n : c + n + 2],
        root[c + n : c + n + 2],
        np.zeros((2, 4)),
        n,
        rot[c + n + 2 : c + n + 3],
        root[c + n + 2 : c + n + 3],
    )
    ((g_rot, g_root),) = generate_transitions("pmt", [window], {"pmt": tiny_model()})
    assert calls == [n] and g_rot.shape == (n, rot.shape[1], 4) and np.isfinite(g_root).all()
    generate_transitions("inertialization", [window], {})
    assert calls == [n]  # the closed forms are smooth by construction: not smoothed
