"""Finding body parts by joint name, for any humanoid skeleton.

Feature extraction, contacts and facing need the feet, toes, hips and shoulders; names differ
between datasets (Bandai: Foot_L, Toes_L; CMU: LeftFoot, LeftToeBase; others: l_ankle), so we
match on lower-cased fragments and a side marker.
"""

from __future__ import annotations

from dataclasses import dataclass

from motioncore.skeleton import Skeleton


def _side(name: str) -> str | None:
    n = name.lower()
    if any(n.endswith(m) or n.startswith(m) for m in ("_l", ".l", "l_")) or "left" in n:
        return "left"
    if any(n.endswith(m) or n.startswith(m) for m in ("_r", ".r", "r_")) or "right" in n:
        return "right"
    return None


def _find(skeleton: Skeleton, side: str, fragments: tuple[str, ...], exclude: tuple[str, ...] = ()) -> int | None:
    for fragment in fragments:
        for i, name in enumerate(skeleton.joint_names):
            n = name.lower()
            if fragment in n and _side(name) == side and not any(e in n for e in exclude):
                return i
    return None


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


def find_body_parts(skeleton: Skeleton) -> BodyParts:
    """Locate feet, hips and shoulders by name; ValueError naming what is missing."""
    found = {
        "left_ankle": _find(skeleton, "left", ("foot", "ankle")),
        "left_toe": _find(skeleton, "left", ("toe",)),
        "right_ankle": _find(skeleton, "right", ("foot", "ankle")),
        "right_toe": _find(skeleton, "right", ("toe",)),
        "left_hip": _find(skeleton, "left", ("upleg", "upperleg", "thigh", "hip")),
        "right_hip": _find(skeleton, "right", ("upleg", "upperleg", "thigh", "hip")),
        "left_shoulder": _find(skeleton, "left", ("upperarm", "arm", "shoulder"), exclude=("fore", "lower")),
        "right_shoulder": _find(skeleton, "right", ("upperarm", "arm", "shoulder"), exclude=("fore", "lower")),
    }
    missing = [k for k, v in found.items() if v is None]
    if missing:
        raise ValueError(f"cannot find {', '.join(missing)} among joints {', '.join(skeleton.joint_names)}")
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
