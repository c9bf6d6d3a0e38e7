"""S(t): plan_position_at / plan_segment_at / plan_facing_at over a real plan."""

from __future__ import annotations

import numpy as np
import pytest

from services.scheduler.domain import plan_facing_at, plan_frames, plan_position_at, plan_segment_at


@pytest.fixture()
def plan(scheduler, park):
    return scheduler.plan("He walks to the bench and bows. Then he runs to the gate.", park)


def test_segment_boundaries(plan):
    for i, seg in enumerate(plan.segments):
        assert plan_segment_at(plan, seg.start_s) == i
        assert plan_segment_at(plan, (seg.start_s + seg.end_s) / 2) == i
    assert plan_segment_at(plan, -1.0) == 0
    assert plan_segment_at(plan, plan.duration_s) == len(plan.segments) - 1
    assert plan_segment_at(plan, plan.duration_s + 100) == len(plan.segments) - 1
    assert plan_frames(plan) == round(plan.duration_s * 30)


def test_position_follows_path_and_ends_at_locations(plan, park):
    walk, bow, run = plan.segments
    s0 = plan_position_at(plan, 0.0)
    assert (s0.x, s0.z) == pytest.approx(tuple(park["start"]["position"]))
    assert s0.text == "walk" and s0.segment_index == 0 and s0.kind == "locomotion"
    s = plan_position_at(plan, bow.start_s + 0.5)
    assert (s.x, s.z) == pytest.approx((10.0, 0.0), abs=1e-3) and s.action == "bow"
    assert s.facing_deg == pytest.approx(270.0)  # the bench's facing
    end = plan_position_at(plan, plan.duration_s)
    assert (end.x, end.z) == pytest.approx((0.0, 13.5), abs=1e-3)
    # sample k of a locomotion segment is its position at start + k / fps
    k = 37
    s = plan_position_at(plan, walk.start_s + k / plan.fps)
    assert (s.x, s.z) == pytest.approx(tuple(walk.path[k]), abs=1e-6)
    # between samples: linear interpolation
    s = plan_position_at(plan, walk.start_s + (k + 0.5) / plan.fps)
    mid = (np.asarray(walk.path[k]) + np.asarray(walk.path[k + 1])) / 2
    assert (s.x, s.z) == pytest.approx(tuple(mid), abs=1e-6)


def test_facing_matches_direction_of_travel(plan):
    run = plan.segments[2]
    k = len(run.path) // 2
    d = np.asarray(run.path[k + 1]) - np.asarray(run.path[k])
    expected = np.degrees(np.arctan2(d[0], d[1])) % 360
    got = plan_facing_at(plan, run.start_s + k / plan.fps)
    assert abs((got - expected + 180) % 360 - 180) < 1.0
    speeds = np.linalg.norm(np.diff(np.asarray(run.path), axis=0), axis=1) * plan.fps
    assert np.allclose(speeds, run.speed_mps, rtol=0.02)  # arc-length parametrised


def test_sidestep_and_backwards_follow_the_facing_convention(scheduler):
    # facing +Z (0 deg): the character's left is +X (motioncore.character convention)
    scene = {"name": "open", "bounds": {"min": [-10, -10], "max": [10, 10]},
             "start": {"position": [0, 0], "facing": 0},
             "locations": [{"name": "post", "position": [0, -6]}]}
    plan = scheduler.plan("She takes three steps to the left. Then she walks backwards to the post.", scene)
    side, back = plan.segments
    assert side.action == "walk-left" and side.path[-1][0] > 1.0 and abs(side.path[-1][1]) < 1e-6
    assert all(abs(f % 360) < 1e-6 for f in side.facing)  # keeps facing +Z while moving +X
    k = len(back.path) // 2
    d = np.asarray(back.path[k + 1]) - np.asarray(back.path[k])
    travel = np.degrees(np.arctan2(d[0], d[1])) % 360
    assert abs((back.facing[k] - travel - 180 + 180) % 360 - 180) < 1.0  # faces away from travel
    assert back.location == "post" and back.path[-1] == pytest.approx([0, -6])
