"""motioncore.schedule: S(t) sampled once, and every reader of a plan getting the same numbers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from motioncore import CANONICAL_FPS
from motioncore.character import direction_to_angle_deg
from motioncore.schedule import (
    schedule_path_directions,
    schedule_path_positions,
    schedule_positions,
    schedule_segment_index,
)

ROOT = Path(__file__).resolve().parents[2]


def test_samples_are_hit_and_between_them_it_is_linear_in_time() -> None:
    rng = np.random.default_rng(0)
    path = rng.normal(size=(9, 2))
    start, fps = 2.0, 10.0
    at_samples = schedule_path_positions(path, start, fps, start + np.arange(9) / fps)
    np.testing.assert_allclose(at_samples, path, atol=1e-12)
    mid = schedule_path_positions(path, start, fps, start + (np.arange(8) + 0.25) / fps)
    np.testing.assert_allclose(mid, 0.75 * path[:-1] + 0.25 * path[1:], atol=1e-12)
    held = schedule_path_positions(path, start, fps, [start - 5.0, start + 100.0])
    np.testing.assert_array_equal(held, path[[0, -1]])


def test_a_standing_segment_stays_at_its_first_point() -> None:
    path = np.array([[1.0, 2.0], [5.0, 5.0]])
    out = schedule_path_positions(path, 0.0, 30.0, [0.0, 0.02, 1.0], stands=True)
    np.testing.assert_array_equal(out, np.tile(path[0], (3, 1)))
    dirs = schedule_path_directions([90.0, 0.0], 0.0, 30.0, [0.0, 1.0], stands=True)
    np.testing.assert_allclose(direction_to_angle_deg(dirs), [90.0, 90.0])


def test_facing_turns_the_short_way_through_180() -> None:
    # 170 -> -170 degrees: 20 degrees through 180, not 340 back through 0
    dirs = schedule_path_directions([170.0, -170.0], 0.0, 1.0, [0.5])
    assert abs(abs(float(direction_to_angle_deg(dirs)[0])) - 180.0) < 1e-9


def test_segment_index_is_the_last_start_at_or_before_t() -> None:
    starts = [0.0, 1.0, 2.5]
    got = schedule_segment_index(starts, [-1.0, 0.0, 0.99, 1.0, 2.4, 2.5, 99.0])
    assert got.tolist() == [0, 0, 0, 1, 1, 2, 2]
    with pytest.raises(ValueError, match="starts_s"):
        schedule_segment_index([], [0.0])


def test_positions_pick_each_time_s_segment() -> None:
    walk = [[0.0, z] for z in np.arange(31) / 30]  # 1 m along +Z in 1 s
    out = schedule_positions([0.0, 1.0], [walk, [[3.0, 3.0]]], [False, True], 30.0, [0.5, 1.0, 1.5])
    np.testing.assert_allclose(out, [[0.0, 0.5], [3.0, 3.0], [3.0, 3.0]], atol=1e-12)
    with pytest.raises(ValueError, match="one path and one stands flag per segment"):
        schedule_positions([0.0, 1.0], [walk], [False], 30.0, [0.0])


def test_the_scheduler_retrieval_and_the_metrics_read_a_plan_alike() -> None:
    """The three readers of a real plan (the demo story's) give the same bits at every frame."""
    from gateway.metrics import plan_positions
    from proto.v1.plan import Scene
    from services.retrieval.domain.plan_track import plan_track
    from services.scheduler.domain import Scheduler, plan_position_at, plan_positions_at

    scene = Scene.model_validate(json.loads((ROOT / "examples/scenes/park.json").read_text()))
    plan = Scheduler().plan((ROOT / "examples/stories/park.txt").read_text(), scene)
    assert plan.fps == CANONICAL_FPS
    times = np.arange(int(round(plan.duration_s * plan.fps)) + 1) / plan.fps
    scheduler = plan_positions_at(plan, times)
    np.testing.assert_array_equal(plan_positions(plan, times), scheduler)
    track = plan_track(plan)
    np.testing.assert_array_equal(track.positions, scheduler)
    for k in range(0, len(times), 37):
        s = plan_position_at(plan, float(times[k]))
        assert (s.x, s.z) == tuple(scheduler[k])
        assert s.facing_deg == float(track.facing[k]) % 360.0
