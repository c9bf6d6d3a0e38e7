"""The body of a humanoid skeleton: the joints retargeting maps, by role, in chains.

Joints found by role (motioncore.joint_roles) are extended here to chains: the spine from the
hips to the chest (the arms' common ancestor), the neck, and per limb the clavicle, upper arm,
forearm, hand, or the thigh, knee, ankle, toe; twist and roll helper joints between two roles
are passed over. Used by retargeting, the canonical pose, mirroring and the body mesh.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from motioncore.joint_names import joint_side, joint_stem
from motioncore.joint_roles import RoleError, find_roles
from motioncore.rig import RetargetError
from motioncore.skeleton import Skeleton, ancestors

_SKIP_STEMS = ("twist", "roll", "share", "helper")  # joints between two roles, not roles themselves


@dataclass(frozen=True)
class Limb:
    root: int | None  # clavicle (arms) where the rig has one; None for legs
    upper: int  # upper arm / thigh
    lower: int  # forearm / knee (shin)
    end: int  # hand / ankle
    tip: int | None  # toe (legs); None for arms


@dataclass(frozen=True)
class Body:
    """The joints retargeting maps, by role, found from the names and the hierarchy."""

    hips: int
    spine: tuple[int, ...]  # above the hips up to the chest (the arms' common ancestor), bottom up
    neck: tuple[int, ...]  # above the chest, below the head
    head: int | None
    arms: tuple[Limb, Limb]  # left, right
    legs: tuple[Limb, Limb]  # left, right

    def leg_length(self, positions: np.ndarray) -> float:
        """Mean thigh + shin length (metres) of positions (J, 3)."""
        return float(
            np.mean(
                [
                    np.linalg.norm(positions[leg.lower] - positions[leg.upper])
                    + np.linalg.norm(positions[leg.end] - positions[leg.lower])
                    for leg in self.legs
                ]
            )
        )


def joint_path(skeleton: Skeleton, top: int, bottom: int) -> list[int]:
    """Joints from `bottom` up to (excluding) `top`, bottom first; RetargetError if top is no ancestor."""
    out, j = [], bottom
    while j != top:
        if j < 0:
            raise RetargetError(f"{skeleton.joint_names[top]} is not above {skeleton.joint_names[bottom]}")
        out.append(j)
        j = skeleton.parents[j]
    return out


def _common_ancestor(skeleton: Skeleton, *joints: int) -> int:
    chains = [ancestors(skeleton, j) for j in joints]
    shared = set(chains[0]).intersection(*chains[1:])
    return next(j for j in chains[0] if j in shared)


def _parent_role(skeleton: Skeleton, joint: int) -> int:
    """The parent of `joint`, past twist/roll helper joints."""
    p = skeleton.parents[joint]
    while p > 0 and any(s in joint_stem(skeleton.joint_names[p]) for s in _SKIP_STEMS):
        p = skeleton.parents[p]
    return p


def find_body(skeleton: Skeleton, joint_map: Mapping[str, str] | None = None) -> Body:
    """The Body of a humanoid skeleton; RetargetError naming what is missing.

    joint_map: role -> joint name (motioncore.joint_roles.ROLES), overriding the names' roles."""
    try:
        roles = find_roles(skeleton, joint_map)
    except RoleError as exc:
        raise RetargetError(str(exc)) from exc
    def joint(role: str) -> int:
        found = roles.get(role)
        if found is None:
            raise RetargetError(f"cannot find the {role.replace('_', ' ')} among {', '.join(skeleton.joint_names)}; "
                                f"name it in a joint map ({role}: JOINT)")
        return found

    for role in ("left_hand", "right_hand", "left_knee", "right_knee"):
        joint(role)
    upper = (joint("left_shoulder"), joint("right_shoulder"))
    thighs = (joint("left_thigh"), joint("right_thigh"))
    chest = _common_ancestor(skeleton, *upper)
    hips = joint("hips") if joint_map and "hips" in joint_map else _common_ancestor(skeleton, *thighs, chest)
    spine = tuple(reversed(joint_path(skeleton, hips, chest))) if chest != hips else ()
    head = roles.get("head")
    if head is not None and chest not in ancestors(skeleton, head):
        head = None
    neck = tuple(reversed(joint_path(skeleton, chest, skeleton.parents[head])))[:] if head is not None else ()
    neck = tuple(j for j in neck if j != chest)
    arms = []
    for side, up in zip(("left", "right"), upper, strict=True):
        hand = joint(f"{side}_hand")
        fore = _parent_role(skeleton, hand)
        if fore == up or up not in ancestors(skeleton, fore):
            raise RetargetError(f"the {side} hand ({skeleton.joint_names[hand]}) is not below a forearm below "
                                f"the {side} upper arm ({skeleton.joint_names[up]})")
        clav = skeleton.parents[up]
        root = clav if clav != chest and joint_side(skeleton.joint_names[clav]) == side else None
        arms.append(Limb(root, up, fore, hand, None))
    legs = []
    for side in ("left", "right"):
        legs.append(Limb(None, joint(f"{side}_thigh"), joint(f"{side}_knee"), joint(f"{side}_ankle"),
                         roles[f"{side}_toe"]))
    return Body(hips, spine, neck, head, (arms[0], arms[1]), (legs[0], legs[1]))
