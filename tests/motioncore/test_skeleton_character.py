"""Forward kinematics on hand-made poses; character space and contacts conventions."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore import character as C
from motioncore.contacts import foot_contacts, foot_sliding, joint_speeds
from motioncore.resample import resample_motion
from motioncore.rotations import axis_rotation_quat, quat_identity
from motioncore.skeleton import Motion, Skeleton, forward_kinematics


def chain() -> Skeleton:
    # root -> a (1 m along +Y) -> b (0.5 m along +X of a)
    return Skeleton(("root", "a", "b"), (-1, 0, 1), np.array([[0, 0, 0], [0, 1.0, 0], [0.5, 0, 0]]))


def test_fk_rest_pose_sums_offsets():
    pos, glob = forward_kinematics(chain(), quat_identity((1, 3)), np.array([[1.0, 2.0, 3.0]]))
    assert np.allclose(pos[0], [[1, 2, 3], [1, 3, 3], [1.5, 3, 3]])
    assert np.allclose(glob, quat_identity((1, 3)))


def test_fk_rotated_parent_moves_children():
    rot = quat_identity((1, 3))
    rot[0, 1] = axis_rotation_quat("Z", np.pi / 2)  # a turns 90 degrees about Z: its +X becomes +Y
    pos, _ = forward_kinematics(chain(), rot, np.zeros((1, 3)))
    assert np.allclose(pos[0, 2], [0.0, 1.5, 0.0])
    rot[0, 0] = axis_rotation_quat("Y", np.pi / 2)  # root turns 90 about Y: +Y offset unaffected
    pos, _ = forward_kinematics(chain(), rot, np.zeros((1, 3)))
    assert np.allclose(pos[0, 1], [0.0, 1.0, 0.0]) and np.allclose(pos[0, 2], [0.0, 1.5, 0.0])


def test_fk_vectorised_over_frames_equals_per_frame():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(7, 3, 4))
    root = rng.normal(size=(7, 3))
    pos, _ = forward_kinematics(chain(), q, root)
    for t in range(7):
        assert np.allclose(forward_kinematics(chain(), q[t], root[t])[0], pos[t])


def test_fk_rejects_bad_shapes():
    with pytest.raises(ValueError):
        forward_kinematics(chain(), quat_identity((2, 4)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="parents must precede"):
        Skeleton(("a", "b"), (-1, 1), np.zeros((2, 3)))


def test_facing_convention_and_character_space():
    # left at +X, right at -X -> facing +Z (angle 0)
    d = C.facing_directions(np.array([[0.1, 1, 0]]), np.array([[-0.1, 1, 0]]))
    assert np.allclose(d, [[0, 1]]) and np.isclose(C.direction_to_angle_deg(d)[0], 0.0)
    assert np.allclose(C.angle_to_direction(90.0), [1, 0])
    assert np.allclose(C.rotate_ground(np.array([0.0, 1.0]), 90.0), [1, 0])
    # a point 1 m in front of a character facing +X is at (0, 1) in character space
    p = C.to_character_space(np.array([3.0, 2.0]), np.array([2.0, 2.0]), 90.0)
    assert np.allclose(p, [0, 1])
    assert np.allclose(C.from_character_space(p, np.array([2.0, 2.0]), 90.0), [3, 2])
    assert np.isclose(C.wrap_angle_deg(270.0), -90.0) and np.isclose(C.wrap_angle_deg(-180.0), 180.0)


def test_the_angle_wrap_gives_a_float_the_bits_of_the_array_form():
    angles = np.random.default_rng(5).uniform(-1000.0, 1000.0, 2000)
    angles = np.concatenate([angles, [-540.0, -180.0, -1e-14, 0.0, 1e-14, 180.0, 180.0 + 1e-13, 540.0]])
    as_floats = np.array([C.wrap_angle_deg(float(a)) for a in angles])
    np.testing.assert_array_equal(as_floats, C.wrap_angle_deg(angles))
    assert all(type(C.wrap_angle_deg(float(a))) is float for a in angles[:5])
    assert np.all((C.wrap_angle_deg(angles) > -180.0) & (C.wrap_angle_deg(angles) <= 180.0))


def test_ground_transform_between_maps_pose_onto_target():
    r, t = C.ground_transform_between(np.array([1.0, 2.0]), 30.0, np.array([-3.0, 4.0]), 120.0)
    pos, rot = C.apply_ground_transform(np.array([[1.0, 0.9, 2.0]]), quat_identity((1,)), r, t)
    assert np.allclose(pos, [[-3.0, 0.9, 4.0]]) and np.isclose(r, 90.0)


def test_contacts_low_and_slow_only():
    fps = 30.0
    t = np.arange(30) / fps
    planted = np.stack([np.zeros(30), np.full(30, 0.05), np.zeros(30)], -1)
    swinging = np.stack([2.0 * t, np.full(30, 0.05), np.zeros(30)], -1)  # 2 m/s
    lifted = np.stack([np.zeros(30), np.full(30, 0.4), np.zeros(30)], -1)
    feet = np.stack([planted, swinging, lifted], axis=1)
    c = foot_contacts(feet, fps, np.array([0.08, 0.08, 0.08]))
    assert c[:, 0].all() and not c[:, 1].any() and not c[:, 2].any()
    assert np.allclose(joint_speeds(feet, fps)[:, 1], 2.0)
    assert np.isclose(foot_sliding(feet[:, :2], np.ones((30, 2), bool), fps), 1.0)


def test_resample_to_30_fps_keeps_duration_and_endpoints():
    sk = chain()
    n = 61  # 1 s at 60 fps
    root = np.stack([np.linspace(0, 1, n), np.zeros(n), np.zeros(n)], -1)
    rot = np.repeat(quat_identity((1, 3)), n, axis=0)
    m30 = resample_motion(Motion(sk, rot, root, fps=60.0), 30.0)
    assert m30.nframes == 31 and m30.fps == 30.0
    assert np.allclose(m30.root_positions[[0, -1], 0], [0, 1]) and np.allclose(m30.root_positions[15, 0], 0.5)


def test_joint_positions_equal_forward_kinematics_on_real_motion(bandai1_files):
    from motioncore.bvh import bvh_to_motion, read_bvh
    from motioncore.skeleton import joint_positions

    motion = bvh_to_motion(read_bvh(bandai1_files[5]))
    full, _ = forward_kinematics(motion.skeleton, motion.rotations, motion.root_positions)
    assert np.allclose(joint_positions(motion.skeleton, motion.rotations, motion.root_positions), full, atol=1e-9)
    feet = [15, 16, 19, 20]
    assert np.allclose(joint_positions(motion.skeleton, motion.rotations, motion.root_positions, feet), full[:, feet])
    with pytest.raises(ValueError):
        joint_positions(motion.skeleton, motion.rotations[:, :3], motion.root_positions)
