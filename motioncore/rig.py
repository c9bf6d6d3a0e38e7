"""A rig: a skeleton and its rest pose, what a motion is retargeted from and to
(motioncore.retarget) and what a GLB skins (motioncore.glb).

The rest pose is the joints' local rest rotations (identity for a BVH rig, the nodes'
rotations for a glTF one) and the root's rest position. Read from a file by
motioncore.rig_bvh.rig_from_bvh and motioncore.glb.rig_from_glb.
Quaternions (w, x, y, z); metres; Y up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motioncore.rotations import quat_identity
from motioncore.skeleton import Skeleton, forward_kinematics


class RetargetError(ValueError):
    """A rig that cannot be retargeted to (roles missing, no upright rest pose)."""


@dataclass(frozen=True)
class Rig:
    """A skeleton and its rest pose. offsets: the joints' rest translations in the parent's
    frame (metres); rest_rotations (J, 4) local; rest_root (3,) metres, feet near y = 0."""

    skeleton: Skeleton
    rest_rotations: np.ndarray
    rest_root: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.rest_rotations) != (self.skeleton.njoints, 4) or np.shape(self.rest_root) != (3,):
            raise ValueError(
                f"rest_rotations must be ({self.skeleton.njoints}, 4) and rest_root (3,), "
                f"got {np.shape(self.rest_rotations)}, {np.shape(self.rest_root)}"
            )

    @staticmethod
    def identity_rest(skeleton: Skeleton, rest_root: np.ndarray | None = None) -> Rig:
        """A BVH-style rig: the rest pose is zero rotations."""
        return Rig(skeleton, quat_identity((skeleton.njoints,)), np.zeros(3) if rest_root is None else rest_root)

    def rest_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions (J, 3), global rotations (J, 4)) of the rest pose."""
        return forward_kinematics(self.skeleton, self.rest_rotations, self.rest_root)
