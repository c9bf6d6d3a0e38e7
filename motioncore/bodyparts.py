"""Finding body parts by joint name, for any humanoid skeleton.

Feature extraction, contacts and facing need the feet, toes, hips and shoulders; names differ
between datasets (Bandai: Foot_L, Toes_L; CMU: LeftFoot, LeftToeBase; Mixamo, Character
Creator, Biped: mixamorig:LeftFoot, CC_Base_L_Foot, Bip01 L Foot), so roles are read from
the names' side words and stems (motioncore.joint_roles), or given by a joint map.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from motioncore.joint_names import joint_side
from motioncore.joint_roles import find_roles
from motioncore.skeleton import Skeleton


def _side(name: str) -> str | None:
    return joint_side(name)


@dataclass(frozen=True)
class BodyParts:
    left_ankle: int
    left_toe: int
    right_ankle: int
    right_toe: int
    left_hip: int
    right_hip: int
    left_shoulder: int
    right_shoulder: int
    upper_body: tuple[int, ...]  # joints above the hips' children (spine, arms, head)

    @property
    def feet(self) -> tuple[int, int, int, int]:
        """Contact joints in the order used everywhere: (left ankle, left toe, right ankle, right toe)."""
        return (self.left_ankle, self.left_toe, self.right_ankle, self.right_toe)


def find_body_parts(skeleton: Skeleton, joint_map: Mapping[str, str] | None = None) -> BodyParts:
    """Locate feet, hips and shoulders by name (or by `joint_map`, role -> joint name);
    motioncore.joint_roles.RoleError (a ValueError) naming what is missing."""
    roles = find_roles(skeleton, joint_map)
    found = {
        "left_ankle": roles["left_ankle"], "left_toe": roles["left_toe"],
        "right_ankle": roles["right_ankle"], "right_toe": roles["right_toe"],
        "left_hip": roles["left_thigh"], "right_hip": roles["right_thigh"],
        "left_shoulder": roles["left_shoulder"], "right_shoulder": roles["right_shoulder"],
    }
    legs = set()
    for start in (found["left_hip"], found["right_hip"]):
        assert start is not None
        legs |= _descendants(skeleton, start) | {start}
    upper = tuple(i for i in range(1, skeleton.njoints) if i not in legs)
    return BodyParts(upper_body=upper, **found)  # type: ignore[arg-type]


def _descendants(skeleton: Skeleton, joint: int) -> set[int]:
    out: set[int] = set()
    for j, p in enumerate(skeleton.parents):
        if p == joint or p in out:
            out.add(j)
    return out
