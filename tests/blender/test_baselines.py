"""Classical baselines on synthetic data with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import axis_angle_to_quat, quat_angle_between, quat_normalize
from services.blender.domain.baselines import inertialization, interpolation, quintic_decay, zero_velocity


def _linear_motion(nframes: int, velocity=(0.03, 0.0, 0.05), spin_rad_per_frame: float = 0.02):
    """Root at constant velocity, every joint spinning about a fixed axis at constant rate."""
    tau = np.arange(nframes, dtype=float)
    root = np.array([1.0, 0.9, -2.0]) + tau[:, None] * np.asarray(velocity)
    axis = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])
    rot = axis_angle_to_quat(np.broadcast_to((tau * spin_rad_per_frame)[:, None, None] * axis, (nframes, 4, 3)))
    return rot, root


def _split(rot, root, ctx=10, n=8):
    return rot[:ctx], root[:ctx], rot[ctx + n :], root[ctx + n :], rot[ctx : ctx + n], root[ctx : ctx + n]


def test_zero_velocity_holds_the_last_context_frame():
    rot, root = _linear_motion(20)
    c_rot, c_root, g_rot, g_root, _, _ = _split(rot, root)
    out_rot, out_root = zero_velocity(c_rot, c_root, g_rot, g_root, 8)
    assert out_rot.shape == (8, 4, 4) and out_root.shape == (8, 3)
    np.testing.assert_allclose(out_root, np.repeat(c_root[-1:], 8, axis=0))
    np.testing.assert_allclose(out_rot, np.repeat(c_rot[-1:], 8, axis=0))


def test_interpolation_recovers_linear_motion_exactly():
    rot, root = _linear_motion(20)
    c_rot, c_root, g_rot, g_root, t_rot, t_root = _split(rot, root)
    out_rot, out_root = interpolation(c_rot, c_root, g_rot, g_root, 8)
    np.testing.assert_allclose(out_root, t_root, atol=1e-12)
    assert quat_angle_between(out_rot, t_rot).max() < 1e-6


def test_interpolation_is_batched():
    rot, root = _linear_motion(20)
    c_rot, c_root, g_rot, g_root, t_rot, _ = _split(rot, root)
    out_rot, out_root = interpolation(
        c_rot[None].repeat(3, 0), c_root[None].repeat(3, 0), g_rot[None].repeat(3, 0), g_root[None].repeat(3, 0), 8
    )
    assert out_rot.shape == (3, 8, 4, 4) and out_root.shape == (3, 8, 3)
    assert quat_angle_between(out_rot[2], t_rot).max() < 1e-6


def test_quintic_decay_boundary_conditions():
    taus = np.linspace(0, 10, 1001)
    x = quintic_decay(np.array(1.0), np.array(0.0), 10.0, taus)
    assert x[0] == pytest.approx(1.0) and x[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(x) <= 1e-12)  # monotone decay when starting at rest
    dx = np.gradient(x, taus)
    assert abs(dx[0]) < 1e-2 and abs(dx[-1]) < 1e-2
    # initial velocity toward zero is honoured; moving away is clamped to rest
    x2 = quintic_decay(np.array(1.0), np.array(-0.05), 10.0, taus)
    assert (x2[1] - x2[0]) / (taus[1] - taus[0]) == pytest.approx(-0.05, abs=5e-3)
    x3 = quintic_decay(np.array(1.0), np.array(0.3), 10.0, taus)
    np.testing.assert_allclose(x3, x, atol=1e-12)
    # a large velocity shortens the blend (t1 = -5 x0 / v0) so the offset never overshoots
    x4 = quintic_decay(np.array(1.0), np.array(-1.0), 10.0, taus)
    assert np.all(x4 >= -1e-9) and np.all(x4[taus >= 5.0] == 0.0)


def test_inertialization_is_exact_for_linear_motion_and_lands_on_target():
    # a root at constant velocity: the destination (target moving at its own velocity) is the
    # true motion and the offset is zero, so inertialization reproduces it exactly
    rot, root = _linear_motion(20, spin_rad_per_frame=0.0)
    c_rot, c_root, g_rot, g_root, t_rot, t_root = _split(rot, root)
    out_rot, out_root = inertialization(c_rot, c_root, g_rot, g_root, 8)
    np.testing.assert_allclose(out_root, t_root, atol=1e-9)
    assert quat_angle_between(out_rot, t_rot).max() < 1e-6


def test_inertialization_decays_an_offset_smoothly():
    rot, root = _linear_motion(20, velocity=(0, 0, 0), spin_rad_per_frame=0.0)
    c_rot, c_root, g_rot, g_root, _, _ = _split(rot, root)
    g_root = g_root + np.array([0.5, 0.0, 0.0])  # the target stands 0.5 m to the side
    g_rot = quat_normalize(np.broadcast_to(axis_angle_to_quat(np.array([0, 0.6, 0])), g_rot.shape).copy())
    out_rot, out_root = inertialization(c_rot, c_root, g_rot, g_root, 8)
    x = out_root[:, 0] - c_root[-1, 0]
    assert np.all(np.diff(x) > 0) and 0 < x[0] < 0.05 and 0.45 < x[-1] < 0.5
    ang = quat_angle_between(out_rot[:, 0], g_rot[0, 0])
    assert np.all(np.diff(ang) < 0) and ang[-1] < 0.05
