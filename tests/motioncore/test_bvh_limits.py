"""Hostile BVH hierarchies are refused while they are read: joint count, depth and
names are capped before any work that grows with them, and the request's time budget stops
the parse; the BVH we write cannot be corrupted by a joint name."""

from __future__ import annotations

import time

import numpy as np
import pytest

from motioncore import budget
from motioncore.bvh import MAX_BVH_DEPTH, MAX_BVH_JOINTS, BvhError, BvhFile, BvhJoint, read_bvh, write_bvh


def _flat(njoints: int, name: str = "j") -> str:
    """A root with `njoints - 1` children, one frame."""
    kids = "".join(f"JOINT {name}{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}}\n"
                   for k in range(njoints - 1))
    values = " ".join(["0"] * (6 + 3 * (njoints - 1)))
    return (f"HIERARCHY\nROOT root\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
            f"Yrotation\n{kids}}}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n{values}\n")


def _deep(depth: int) -> str:
    opening = "".join(f"JOINT d{k}\n{{\nOFFSET 0 1 0\n" for k in range(depth))
    closing = "}\n" * depth
    values = " ".join(["0"] * 6)
    return (f"HIERARCHY\nROOT root\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
            f"Yrotation\n{opening}{closing}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n{values}\n")


def test_the_joint_cap_refuses_before_the_work() -> None:
    assert len(read_bvh(_flat(MAX_BVH_JOINTS)).joints) == MAX_BVH_JOINTS
    started = time.perf_counter()
    with pytest.raises(BvhError, match=f"more than {MAX_BVH_JOINTS} joints"):
        read_bvh(_flat(20_000))
    assert time.perf_counter() - started < 2.0  # 20k joints retargeted took ~7 s before the cap


def test_a_deep_hierarchy_is_refused_not_a_recursion_error() -> None:
    assert read_bvh(_deep(MAX_BVH_DEPTH)).joints[-1].name == f"d{MAX_BVH_DEPTH - 1}"
    with pytest.raises(BvhError, match=f"deeper than {MAX_BVH_DEPTH}"):
        read_bvh(_deep(MAX_BVH_DEPTH + 1))
    with pytest.raises(BvhError, match=f"more than {MAX_BVH_JOINTS} joints"):  # counted before it is walked
        read_bvh(_deep(5000))


@pytest.mark.parametrize("name", ["bad\x00name", "esc\x1b[31m", "x" * 200, "del\x7f"])
def test_joint_names_with_control_characters_or_too_long_are_refused(name: str) -> None:
    with pytest.raises(BvhError, match="joint name"):
        read_bvh(_flat(3, name=name))


def test_the_time_budget_stops_the_parse() -> None:
    with budget.within(0.0), pytest.raises(budget.BudgetExceeded, match="BVH"):
        time.sleep(0.001)
        read_bvh(_flat(50))
    assert len(read_bvh(_flat(50)).joints) == 50  # outside a budget: no limit


def test_a_newline_in_a_joint_name_cannot_corrupt_the_bvh_we_write() -> None:
    joints = (BvhJoint("Hips\nMOTION", -1, (0.0, 0.0, 0.0), ("Xposition", "Yposition", "Zposition")),
              BvhJoint("left leg}{", 0, (0.0, -1.0, 0.0), ("Zrotation", "Xrotation", "Yrotation"),
                       (0.0, -1.0, 0.0)))
    text = write_bvh(BvhFile(joints, 1 / 30, np.zeros((2, 6))))
    back = read_bvh(text)
    assert [j.name for j in back.joints] == ["Hips_MOTION", "left_leg__"]
    assert back.nframes == 2 and back.joints[1].parent == 0
