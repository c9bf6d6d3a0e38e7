"""Retargeting (motioncore.retarget; the body, the canonical pose and BVH rigs it reads:
motioncore.body, canonical_pose, rig_bvh) onto synthetic rigs made from the Bandai skeleton in
code (motioncore.synthetic_rigs): other names, 20 % longer legs, an A-pose rest, bone axes of their
own, a static root above the hips.

On every rig, for captured clips of the database (walks, turns, runs, a dash, waves, a bow,
a kick): the feet are on the floor where the source's are (within 3 cm), the foot skate
ratio is within 10 % of the source's (GMD's), the hips keep the source's ground path at the
rig's own height, no joint's rotation jumps more than 90 degrees from one frame to the next, and the
arms and spine point exactly where the source's do.
"""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.story_metrics import SKATE_HEIGHT_M, SKATE_SPEED_MPS, foot_skate_flags
from motioncore.body import find_body
from motioncore.bvh import bvh_to_motion, motion_to_bvh, read_bvh, write_bvh
from motioncore.canonical_pose import canonical_pose, standing_frame, tpose_rig
from motioncore.metrics import foot_rest_heights
from motioncore.retarget import build_retargeter, retarget
from motioncore.rig import RetargetError, Rig
from motioncore.rig_bvh import rig_from_bvh
from motioncore.rotations import quat_angle_between
from motioncore.skeleton import Motion, Skeleton, forward_kinematics, globals_to_locals
from tests.motioncore.rigs import synthetic_rig

CONTENTS = ("walk", "walk-turn-left", "run", "dash", "wave-right-hand", "bow", "kick", "walk-back")


@pytest.fixture(scope="module")
def source(motion_db):
    """(the database's T-pose rig, its planted foot heights (4,), clips [(rotations, root, contacts)])."""
    db = motion_db
    body = find_body(db.skeleton)
    feet = list(db.body_parts.feet)
    rest = foot_rest_heights(np.asarray(db.positions[::50][:, feet, 1]), np.asarray(db.contacts[::50]))
    sample = np.arange(0, db.rotations.shape[0], 97)
    f = int(sample[standing_frame(body, np.asarray(db.positions[sample], dtype=np.float64))])
    rig = tpose_rig(db.skeleton, body, np.asarray(db.rotations[f], float), np.asarray(db.root_positions[f], float),
                    float(rest.min()))
    clips = []
    for content in CONTENTS:
        c = next(c for c in db.clips if c.content == content)
        span = slice(c.start, c.start + c.nframes)
        clips.append((np.asarray(db.rotations[span], float), np.asarray(db.root_positions[span], float),
                      np.asarray(db.contacts[span]) > 0.5))
    return rig, rest, clips


RIGS = {
    "mixamo, legs +20 %, A-pose": dict(names="mixamo", leg_scale=1.2, a_pose_deg=45.0),
    "cc, legs +20 %, A-pose, own bone axes": dict(names="cc", leg_scale=1.2, a_pose_deg=45.0, rest_axes_seed=3),
    "blender, legs -10 %, A-pose 30, root on the floor": dict(names="blender", leg_scale=0.9, a_pose_deg=30.0,
                                                              ground_root=True, rest_axes_seed=5),
}


def _feet(rig: Rig) -> list[int]:
    body = find_body(rig.skeleton)
    return [j for leg in body.legs for j in (leg.end, leg.tip)]


def _direction(positions: np.ndarray, a: int, b: int) -> np.ndarray:
    d = positions[:, b] - positions[:, a]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("variant", list(RIGS))
def test_retargeting_keeps_feet_planted_and_bones_pointing_the_same_way(source, variant: str) -> None:
    rig, rest, clips = source
    target = synthetic_rig(rig, **RIGS[variant])
    rt = build_retargeter(rig, target, source_foot_rest_m=rest)
    assert rt.scale == pytest.approx(RIGS[variant]["leg_scale"], rel=1e-6)
    tfeet, sfeet = _feet(target), _feet(rig)
    planted = np.array([rt.target_ankle_m, rest[1], rt.target_ankle_m, rest[3]])
    sb, tb = rt.source_body, rt.target_body
    pairs = [(sb.arms[0].upper, sb.arms[0].lower, tb.arms[0].upper, tb.arms[0].lower),
             (sb.arms[1].lower, sb.arms[1].end, tb.arms[1].lower, tb.arms[1].end),
             (sb.hips, sb.spine[-1], tb.hips, tb.spine[-1]), (sb.spine[-1], sb.head, tb.spine[-1], tb.head)]
    skate_s, skate_t, frames = [], [], []
    for rotations, root, contacts in clips:
        out_rot, out_root = retarget(rt, rotations, root)
        assert out_rot.shape == (len(rotations), target.skeleton.njoints, 4)
        src, _ = forward_kinematics(rig.skeleton, rotations, root)
        tgt, _ = forward_kinematics(target.skeleton, out_rot, out_root)
        # feet on the floor where the source's are: heights over the planted height agree (3 cm)
        lift_s = src[:, sfeet, 1] - rest
        lift_t = tgt[:, tfeet, 1] - planted
        assert np.abs(lift_t - rt.scale * lift_s)[contacts].max() < 0.03, variant
        on_floor = contacts & (np.abs(lift_s) < 0.01)  # the source foot is down: so is the target's
        assert np.abs(lift_t[on_floor]).max() < 0.03, variant
        # no flips: every joint turns less than 90 degrees between frames
        assert np.degrees(quat_angle_between(out_rot[1:], out_rot[:-1])).max() < 90.0
        for a, b, c, d in pairs:  # world directions of the arms and the spine: the source's
            cos = np.sum(_direction(src, a, b) * _direction(tgt, c, d), axis=-1)
            assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.5, variant
        # the hips keep the source's ground path (the plan's places), at the rig's own height
        s_hips, t_hips = src[:, sb.hips], tgt[:, tb.hips]
        assert np.abs(t_hips[:, [0, 2]] - s_hips[:, [0, 2]]).max() < 1e-6, variant
        own = rt.target_ankle_m + rt.scale * (s_hips[:, 1] - rt.source_ankle_m)
        assert np.all(t_hips[:, 1] <= own + 1e-6) and np.median(own - t_hips[:, 1]) < 0.01, variant
        # GMD skate ratio (evaluation.story_metrics): the feet keep the source's footprints
        skate_s.append(foot_skate_flags(src[:, sfeet], rest, 30.0).mean())
        # with the height threshold scaled to the rig, as its lifts are (the speed is the
        # source's: the footprints are)
        skate_t.append([foot_skate_flags(tgt[:, tfeet], planted, 30.0).mean(),
                        foot_skate_flags(tgt[:, tfeet], planted, 30.0, SKATE_HEIGHT_M * rt.scale,
                                         SKATE_SPEED_MPS).mean()])
        frames.append(len(rotations))
    s = np.average(skate_s, weights=frames)
    t_same, t_scaled = np.average(skate_t, axis=0, weights=frames)
    assert abs(t_scaled - s) <= 0.10 * s, (variant, s, t_scaled)
    # with the benchmark's own 5 cm the ratio moves with the lifts (x0.9-1.2), not with sliding
    assert t_same <= 1.25 * s, (variant, s, t_same)


def test_the_canonical_pose_is_the_same_from_a_t_and_an_a_pose(source) -> None:
    rig, _, _ = source
    t_rig = synthetic_rig(rig, names="mixamo")
    a_rig = synthetic_rig(rig, names="mixamo", a_pose_deg=45.0, rest_axes_seed=1)
    body = find_body(t_rig.skeleton)
    positions = []
    for r in (t_rig, a_rig):
        glob = canonical_pose(r.skeleton, body, r.rest_rotations, r.rest_root)
        positions.append(forward_kinematics(r.skeleton, globals_to_locals(r.skeleton, glob), np.zeros(3))[0])
    assert positions[0] == pytest.approx(positions[1], abs=1e-9)
    arm = body.arms[0]
    d = positions[0][arm.end] - positions[0][arm.upper]
    assert d / np.linalg.norm(d) == pytest.approx([1.0, 0.0, 0.0], abs=1e-9)  # left arm along +X


def test_onto_its_own_rig_the_motion_is_unchanged(source) -> None:
    rig, rest, clips = source
    rt = build_retargeter(rig, rig, source_foot_rest_m=rest)
    rotations, root, _ = clips[0]
    out_rot, out_root = retarget(rt, rotations, root)
    a, _ = forward_kinematics(rig.skeleton, rotations, root)
    b, _ = forward_kinematics(rig.skeleton, out_rot, out_root)
    assert rt.scale == pytest.approx(1.0)
    assert np.abs(a - b).max() < 0.01  # the IK's knee limit moves an almost straight knee a little


def test_roles_of_common_rigs_are_found(source) -> None:
    rig, _, _ = source
    for names in ("mixamo", "cc", "blender"):
        body = find_body(synthetic_rig(rig, names=names).skeleton)
        assert body == find_body(rig.skeleton), names  # the same joints, by index
    bare = Skeleton(("a", "b"), (-1, 0), np.array([[0, 0, 0], [0, 1, 0]], float))
    with pytest.raises(RetargetError, match="cannot find"):
        find_body(bare)


def test_a_bvh_rig_reads_in_its_units_and_rest_pose(source, tmp_path) -> None:
    rig, rest, clips = source
    target = synthetic_rig(rig, names="mixamo", leg_scale=1.2, a_pose_deg=45.0)
    zero = np.tile([1.0, 0, 0, 0], (1, target.skeleton.njoints, 1))
    text = write_bvh(motion_to_bvh(Motion(target.skeleton, zero, target.rest_root[None]), unit_scale=100.0))
    read, note = rig_from_bvh(read_bvh(text))
    assert "unit cm" in note and "zero rotations" in note
    assert read.skeleton.joint_names == target.skeleton.joint_names
    assert read.skeleton.offsets == pytest.approx(target.skeleton.offsets, abs=1e-6)
    # a mocap file whose zero pose is no pose (Bandai's bones all lie along X): its first frame
    rotations, root, _ = clips[0]
    path = tmp_path / "take.bvh"
    path.write_text(write_bvh(motion_to_bvh(Motion(rig.skeleton, rotations[:3], root[:3]), unit_scale=100.0)))
    read, note = rig_from_bvh(read_bvh(path))
    assert "frame 1" in note
    assert bvh_to_motion(read_bvh(path)).skeleton.joint_names == rig.skeleton.joint_names
    rt = build_retargeter(rig, read, source_foot_rest_m=rest)
    assert rt.scale == pytest.approx(1.0, abs=1e-6)
