"""Synthetic rigs made in code from the Bandai skeleton of the motion database (the tests'
and the story benchmark's retargeted rows, evaluation.stories).

Nothing here is committed data: every rig is built in code from the database (itself built
from the CC BY-NC mocap) when a test or a benchmark runs. A rig is the database skeleton in its T-pose
(gateway.rigs.database_rig), changed the ways users' rigs differ from it: other joint names
(Mixamo, Character Creator, Blender), longer legs, an A-pose rest, bone axes of its own (rest
rotations that are not identity, as glTF rigs have), a static root joint above the hips.
"""

from __future__ import annotations

import numpy as np

from motioncore.body import find_body
from motioncore.rig import Rig
from motioncore.rotations import (
    axis_angle_to_quat,
    quat_conjugate,
    quat_identity,
    quat_mul,
    quat_normalize,
    quat_rotate,
)
from motioncore.skeleton import Skeleton


def _names(style: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for s, side in (("L", "Left"), ("R", "Right")):
        parts = {"Shoulder": ("Shoulder", "Clavicle", "shoulder"), "UpperArm": ("Arm", "Upperarm", "upper_arm"),
                 "LowerArm": ("ForeArm", "Forearm", "forearm"), "Hand": ("Hand", "Hand", "hand"),
                 "UpperLeg": ("UpLeg", "Thigh", "thigh"), "LowerLeg": ("Leg", "Calf", "shin"),
                 "Foot": ("Foot", "Foot", "foot"), "Toes": ("ToeBase", "ToeBase", "toe")}
        for bandai, (mixamo, cc, blender) in parts.items():
            out[f"{bandai}_{s}"] = {"mixamo": f"mixamorig:{side}{mixamo}", "cc": f"CC_Base_{s}_{cc}",
                                    "blender": f"{blender}.{s}"}[style]
    middle = {"mixamo": ("mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Neck", "mixamorig:Head"),
              "cc": ("CC_Base_Hip", "CC_Base_Waist", "CC_Base_Spine01", "CC_Base_NeckTwist01", "CC_Base_Head"),
              "blender": ("hips", "spine", "chest", "neck", "head")}[style]
    out.update(dict(zip(("Hips", "Spine", "Chest", "Neck", "Head"), middle, strict=True)))
    return out


def synthetic_rig(
    source: Rig,
    *,
    names: str | None = "mixamo",
    leg_scale: float = 1.0,
    a_pose_deg: float = 0.0,
    rest_axes_seed: int | None = None,
    ground_root: bool = False,
) -> Rig:
    """A rig made from `source` (a T-pose rig): names 'mixamo' | 'cc' | 'blender' | None (kept);
    thighs and shins leg_scale times as long; arms lowered by a_pose_deg in the rest pose; with
    rest_axes_seed, random bone axes (rest rotations) that leave the rest pose's positions as
    they are; ground_root: a static joint 'Root' on the floor, above the hips."""
    positions, _ = source.rest_pose()
    sk = source.skeleton
    body = find_body(sk)
    bones = np.array([positions[j] - positions[p] if p >= 0 else positions[j] for j, p in enumerate(sk.parents)])
    for leg in body.legs:
        bones[leg.lower] *= leg_scale
        bones[leg.end] *= leg_scale
    for arm, sign in zip(body.arms, (1.0, -1.0), strict=True):
        down = axis_angle_to_quat(np.array([0.0, 0.0, -sign * np.radians(a_pose_deg)]))
        bones[arm.lower] = quat_rotate(down, bones[arm.lower])
        bones[arm.end] = quat_rotate(down, bones[arm.end])
    root = bones[0].copy()
    root[1] += (leg_scale - 1.0) * body.leg_length(positions)
    offsets = bones.copy()
    offsets[0] = 0.0
    rename = _names(names) if names else {}
    joint_names = tuple(rename.get(n, n) for n in sk.joint_names)
    parents = sk.parents
    rest = quat_identity((sk.njoints,))
    if rest_axes_seed is not None:  # the same world pose expressed in bones with axes of their own
        axes = quat_normalize(np.random.default_rng(rest_axes_seed).normal(size=(sk.njoints, 4)))
        rest = axes.copy()
        for j, p in enumerate(parents):
            if p >= 0:
                rest[j] = quat_mul(quat_conjugate(axes[p]), axes[j])
                offsets[j] = quat_rotate(quat_conjugate(axes[p]), bones[j])
    if ground_root:
        joint_names = ("Root", *joint_names)
        parents = (-1, *[p + 1 for p in parents])
        offsets = np.concatenate([np.zeros((1, 3)), offsets])
        offsets[1] = root
        rest = np.concatenate([quat_identity((1,)), rest])
        root = np.zeros(3)
    return Rig(Skeleton(joint_names, tuple(parents), offsets), rest, root)


# The story benchmark's retargeted rigs (evaluation.stories RIG_ROWS): how users' rigs differ.
BENCHMARK_RIGS: dict[str, dict] = {
    "legs+20%": dict(names="cc", leg_scale=1.2),
    "legs-10%": dict(names="blender", leg_scale=0.9, ground_root=True),
    "a-pose": dict(names="mixamo", a_pose_deg=45.0),
}
