"""Foreign variants of a Bandai file, made in code at test time (nothing derived is committed).

A variant is the same motion written the way another studio's exporter would: other joint
names (Mixamo, Character Creator), Z up, inches, 60 or 120 fps, the hip height in the root
OFFSET with small root position channels, a T- or bind-pose first frame.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from motioncore.bvh import BvhFile, BvhJoint, bvh_to_motion, motion_to_bvh, read_bvh, write_bvh
from motioncore.resample import resample_motion
from motioncore.rotations import quat_mul, quat_rotate
from motioncore.skeleton import Motion

MIXAMO = {
    "Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine", "Chest": "mixamorig:Spine1", "Neck": "mixamorig:Neck",
    "Head": "mixamorig:Head",
    **{f"{b}_{s}": f"mixamorig:{side}{m}" for s, side in (("L", "Left"), ("R", "Right")) for b, m in (
        ("Shoulder", "Shoulder"), ("UpperArm", "Arm"), ("LowerArm", "ForeArm"), ("Hand", "Hand"),
        ("UpperLeg", "UpLeg"), ("LowerLeg", "Leg"), ("Foot", "Foot"), ("Toes", "ToeBase"))},
}
CHARACTER_CREATOR = {
    "joint_Root": "CC_Base_BoneRoot", "Hips": "CC_Base_Hip", "Spine": "CC_Base_Spine01", "Chest": "CC_Base_Spine02",
    "Neck": "CC_Base_NeckTwist01", "Head": "CC_Base_Head",
    **{f"{b}_{s}": f"CC_Base_{s}_{m}" for s in ("L", "R") for b, m in (
        ("Shoulder", "Clavicle"), ("UpperArm", "Upperarm"), ("LowerArm", "Forearm"), ("Hand", "Hand"),
        ("UpperLeg", "Thigh"), ("LowerLeg", "Calf"), ("Foot", "Foot"), ("Toes", "ToeBase"))},
}
# Y up -> Z up: +90 degrees about X (+Y -> +Z), as Blender turns a Y-up BVH on import.
Y_UP_TO_Z_UP = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])
INCH_M = 0.0254


def rename(bvh: BvhFile, names: dict[str, str]) -> BvhFile:
    joints = tuple(dataclasses.replace(j, name=names.get(j.name, j.name)) for j in bvh.joints)
    return BvhFile(joints, bvh.frame_time, bvh.motion)


def original_motion(path) -> Motion:
    """The Bandai file as the importer reads it (metres, Y up, 30 fps, joint_Root folded in)."""
    return bvh_to_motion(read_bvh(path))


def with_bind_pose(motion: Motion) -> Motion:
    """A bind pose (every joint unrotated, the hips at the origin) before the first frame."""
    rest = np.zeros((1, motion.skeleton.njoints, 4))
    rest[..., 0] = 1.0
    root = np.array([[0.0, float(motion.root_positions[0, 1]), 0.0]])
    return Motion(motion.skeleton, np.concatenate([rest, motion.rotations]),
                  np.concatenate([root, motion.root_positions]), fps=motion.fps)


def variant_text(motion: Motion, *, names: dict[str, str] | None = None, up: str = "y", units_per_m: float = 100.0,
                 fps: float = 30.0, root_height_in_offset: bool = False, bind_pose: bool = False) -> str:
    """The motion written as a foreign exporter would (the importer must undo each choice)."""
    # Bandai's 0.0333333 s frames are 30 fps (as the build takes them): upsample from exactly 30
    m = resample_motion(Motion(motion.skeleton, motion.rotations, motion.root_positions, fps=30.0), fps)
    if bind_pose:
        m = with_bind_pose(m)
    if up == "z":
        turn = np.broadcast_to(Y_UP_TO_Z_UP, m.rotations[:, 0].shape)
        rotations = m.rotations.copy()
        rotations[:, 0] = quat_mul(turn, m.rotations[:, 0])
        m = Motion(m.skeleton, rotations, quat_rotate(turn, m.root_positions), fps=m.fps)
    bvh = motion_to_bvh(m, unit_scale=units_per_m)
    if root_height_in_offset:
        axis = 2 if up == "z" else 1
        height = float(np.median(bvh.motion[:, axis]))
        root = bvh.joints[0]
        offset = (0.0, 0.0, height) if axis == 2 else (0.0, height, 0.0)
        values = bvh.motion.copy()
        values[:, axis] -= height  # the root's Xposition Yposition Zposition come first
        bvh = BvhFile((BvhJoint(root.name, -1, offset, root.channels, root.end_site), *bvh.joints[1:]),
                      bvh.frame_time, values)
    if names:
        bvh = rename(bvh, names)
    return write_bvh(bvh)
