"""The story set: segment accuracy of the embedded parser, stated durations, path validity."""

from __future__ import annotations

import difflib

import numpy as np
import pytest

from proto.v1.plan import Plan, Scene
from services.scheduler.domain.geometry import inside_bounds, obstacle_set, points_clearance
from tests.scheduler.conftest import load_scene_dict

CLEARANCE = 0.3


def _expected(story: dict) -> list[tuple[str, ...]]:
    return [tuple(e.split("|")) for e in story["expected"]]


def _got(plan: Plan) -> list[tuple[str, ...]]:
    return [("L" if s.kind == "locomotion" else "A", s.action, s.location or "-", s.style or "-")
            for s in plan.segments]


def _plan(scheduler, story: dict) -> Plan:
    return scheduler.plan(story["story"], load_scene_dict(story["scene"]))


def test_story_set_size_and_range(stories):
    assert len(stories) >= 30
    words = [len(s["story"].split()) for s in stories]
    assert min(words) <= 6 and max(words) >= 300


def test_segment_accuracy_at_least_90_percent(scheduler, stories):
    matched = total = 0
    misses = []
    for story in stories:
        exp = [e[:4] for e in _expected(story)]
        got = _got(_plan(scheduler, story))
        sm = difflib.SequenceMatcher(a=exp, b=got, autojunk=False)
        m = sum(block.size for block in sm.get_matching_blocks())
        n = max(len(exp), len(got))
        matched += m
        total += n
        if m < n:
            misses.append((story["id"], exp, got))
    accuracy = matched / total
    print(f"segment accuracy {matched}/{total} = {accuracy:.3f}")
    assert accuracy >= 0.9, misses


def test_stated_durations_within_half_a_second(scheduler, stories):
    checked = 0
    for story in stories:
        exp = _expected(story)
        plan = _plan(scheduler, story)
        got = _got(plan)
        sm = difflib.SequenceMatcher(a=[e[:4] for e in exp], b=got, autojunk=False)
        for block in sm.get_matching_blocks():
            for k in range(block.size):
                e = exp[block.a + k]
                if len(e) == 5:
                    seg = plan.segments[block.b + k]
                    assert abs((seg.end_s - seg.start_s) - float(e[4])) <= 0.5, (story["id"], e)
                    assert seg.duration_source in ("story", "fill")
                    checked += 1
    assert checked >= 25


@pytest.mark.parametrize("scene_name", ["park", "plaza"])
def test_paths_clear_inside_and_on_target(scheduler, stories, scene_name):
    scene_dict = load_scene_dict(scene_name)
    scene = Scene.model_validate(scene_dict)
    obs = obstacle_set(scene)
    positions = {loc.name: np.asarray(loc.position) for loc in scene.locations}
    n = 0
    for story in (s for s in stories if s["scene"] == scene_name):
        plan = scheduler.plan(story["story"], scene_dict)
        _check_plan(plan, obs, positions)
        n += 1
    assert n >= 5


def _check_plan(plan: Plan, obs, positions) -> None:
    # the segments are built with model_construct: they must survive a strict round trip
    assert Plan.model_validate_json(plan.model_dump_json()) == plan
    t = 0.0
    prev_end = np.asarray(plan.start_position)
    for seg in plan.segments:
        assert seg.start_s == pytest.approx(t)
        assert seg.end_s > seg.start_s
        assert abs(seg.start_s * plan.fps - round(seg.start_s * plan.fps)) < 1e-6
        t = seg.end_s
        path = np.asarray(seg.path)
        assert len(seg.facing) == len(path)
        if seg.kind == "locomotion":
            assert len(path) == round((seg.end_s - seg.start_s) * plan.fps) + 1
            assert seg.gait in ("walk", "run", "dash")
            if seg.location is not None and seg.duration_source in ("path", "story"):
                assert np.linalg.norm(path[-1] - positions[seg.location]) <= 0.05
        else:
            assert len(path) == 1 and seg.gait is None
        # continuity: each segment starts where the previous one ended
        assert np.linalg.norm(path[0] - prev_end) <= 1e-3
        prev_end = path[-1]
        assert np.all(inside_bounds(path, obs))
        assert np.all(points_clearance(path, obs) >= CLEARANCE - 1e-3), seg.text
    assert plan.duration_s == pytest.approx(t)
