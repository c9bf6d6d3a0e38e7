"""A relative move whose straight line meets an obstacle goes around it to the same end point when
that point is free and reachable; it is shortened to the free part of the line only when its end
is outside the scene, in an obstacle or walled in. Each case says so in a warning naming the move."""

from __future__ import annotations

import numpy as np
import pytest

from services.scheduler.domain import Scheduler
from services.scheduler.domain.geometry import obstacle_set, points_clearance

POST = {"kind": "circle", "center": [0, 5], "radius": 1.0}
FIELD = {"name": "field", "bounds": {"min": [-20, -20], "max": [20, 20]},
         "start": {"position": [0, 0], "facing": 0}, "locations": [], "obstacles": [POST]}


@pytest.fixture(scope="module")
def scheduler() -> Scheduler:
    return Scheduler()


def _clear_of_obstacles(scheduler: Scheduler, scene: dict, path: list) -> bool:
    from services.scheduler.domain.scene import load_scene

    clearance = scheduler.settings.scheduler_clearance_m
    obs = obstacle_set(load_scene(scene, clearance))
    return bool(np.all(points_clearance(np.asarray(path), obs) >= clearance - 1e-3))


def test_a_forward_walk_past_a_post_goes_around_it_to_the_same_end(scheduler):
    plan = scheduler.plan("a person walks 10 m forward and then walks 2 m forward", FIELD)
    around, on = plan.segments
    assert around.path[-1] == pytest.approx([0.0, 10.0], abs=1e-3)  # where the straight walk would end
    assert on.path[-1] == pytest.approx([0.0, 12.0], abs=1e-3)  # "forward" is still +Z afterwards
    assert max(abs(p[0]) for p in around.path) > 1.0  # it went round, not through
    assert _clear_of_obstacles(scheduler, FIELD, around.path)
    assert around.facing[0] != pytest.approx(0.0, abs=1.0) and around.facing[-1] == pytest.approx(0.0, abs=1e-6)
    length = float(np.sum(np.linalg.norm(np.diff(np.asarray(around.path), axis=0), axis=1)))
    assert 10.0 < length < 11.0 and around.speed_mps == pytest.approx(length / around.end_s, rel=0.01)
    (warning,) = plan.warnings
    assert "segment 0 ('a person walks 10 m forward')" in warning and "routed around obstacle 0" in warning


def test_a_routed_move_keeps_a_stated_duration_and_a_backward_walk_its_facing(scheduler):
    plan = scheduler.plan("a person walks 10 m forward in 9 seconds", FIELD)
    (seg,) = plan.segments
    assert seg.end_s == pytest.approx(9.0) and seg.path[-1] == pytest.approx([0, 10], abs=1e-3)
    scene = {**FIELD, "start": {"position": [0, 10], "facing": 0}}
    plan = scheduler.plan("a person walks 10 m backward", scene)
    (back,) = plan.segments
    assert back.action == "walk-back" and back.path[-1] == pytest.approx([0.0, 0.0], abs=1e-3)
    assert all(f == pytest.approx(0.0) for f in back.facing) and _clear_of_obstacles(scheduler, scene, back.path)
    assert any("routed around obstacle 0" in w for w in plan.warnings)


def test_a_move_ending_in_the_obstacle_or_outside_the_scene_is_shortened(scheduler):
    plan = scheduler.plan("a person walks 5 m forward", FIELD)  # (0, 5) is the post's centre
    (seg,) = plan.segments
    assert seg.path[-1][0] == pytest.approx(0.0) and 3.5 < seg.path[-1][1] < 3.75
    (warning,) = plan.warnings
    assert "shortened from 5.00 m" in warning and "its end is inside or within 0.3 m of obstacle 0" in warning
    plan = scheduler.plan("a person walks 30 m forward", {**FIELD, "obstacles": []})
    assert 19.5 < plan.segments[0].path[-1][1] <= 20.0
    assert any("shortened from 30.00 m" in w and "outside the scene" in w for w in plan.warnings)


def test_a_walled_in_end_is_shortened_and_said_so(scheduler):
    walls = [{"kind": "polygon", "points": p} for p in (
        [[-3, 7], [3, 7], [3, 7.5], [-3, 7.5]], [[-3, 12.5], [3, 12.5], [3, 13], [-3, 13]],
        [[-3, 7], [-2.5, 7], [-2.5, 13], [-3, 13]], [[2.5, 7], [3, 7], [3, 13], [2.5, 13]])]
    plan = scheduler.plan("a person walks 10 m forward", {**FIELD, "obstacles": walls})
    (seg,) = plan.segments
    assert 6.0 < seg.path[-1][1] < 7.0
    assert any("shortened from 10.00 m" in w and "no way leads around it" in w for w in plan.warnings)
