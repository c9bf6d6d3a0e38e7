"""Locomotion timed by the database's gait speeds: lookups, run-ups, gait choice, warnings."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from services.scheduler.app import create_app
from services.scheduler.domain import Scheduler
from services.scheduler.domain.speeds import Gait, SpeedTable, travel_time_s
from services.scheduler.domain.vocabulary import BASE_SPEED_MPS

STRAIGHT = {
    "name": "track", "bounds": {"min": [-5, -5], "max": [5, 30]},
    "start": {"position": [0, 0], "facing": 0},
    "locations": [{"name": "gate", "position": [0, 12]}, {"name": "post", "position": [0, 24]}],
}


def row(content, style=None, steady=1.0, lo=None, hi=None, accel_s=0.0, accel_m=0.0, clips=3):
    return {"content": content, "style": style, "steady_mps": steady, "min_mps": lo or steady,
            "max_mps": hi or steady, "accel_s": accel_s, "accel_m": accel_m, "clips": clips}


TABLE = [
    row("walk", steady=1.2, lo=0.5, hi=1.9), row("walk", "happy", steady=1.5), row("walk", "elderly", steady=0.8),
    row("walk", "old", steady=0.6, clips=1),  # dataset-1's 'old' and dataset-2's 'elderly' fold: more clips wins
    row("run", steady=2.8, lo=1.2, hi=3.9, accel_s=0.6, accel_m=1.2),
    row("dash", steady=3.4, lo=2.5, hi=4.1, accel_s=0.8, accel_m=2.0),
]


def test_travel_time_adds_the_run_up_only_from_rest():
    gait = Gait(3.0, accel_s=1.0, accel_m=1.5, min_mps=1.0, max_mps=4.0)
    assert travel_time_s(12.0, gait, from_rest=False) == pytest.approx(4.0)
    assert travel_time_s(12.0, gait, from_rest=True) == pytest.approx(1.0 + 10.5 / 3.0)
    # shorter than the run-up: distance grows with time squared
    assert travel_time_s(0.375, gait, from_rest=True) == pytest.approx(0.5)
    assert travel_time_s(6.0, gait, from_rest=True, factor=0.5) == pytest.approx(1.0 + 5.25 / 1.5)
    # a run-up faster than cruising (a noisy row) never shortens the estimate
    assert travel_time_s(12.0, Gait(3.0, 0.1, 3.0, 1.0, 4.0), from_rest=True) == pytest.approx(4.0)


def test_lookup_style_then_content_then_constants_with_one_warning():
    table = SpeedTable(TABLE)
    assert table.gait("walk", "happy").steady_mps == 1.5
    assert table.gait("walk", "old").steady_mps == 0.8  # 'elderly' (3 clips) over 'old' (1)
    assert table.gait("walk", None).steady_mps == 1.2  # no 'normal' row: the content's
    assert table.gait("walk", "sad").steady_mps == 1.2
    assert table.gait("walk", "happy").max_mps == 1.9  # ranges are the content's
    assert table.warnings == []
    back = table.gait("walk-back", None)
    table.gait("walk-back", "sad")
    assert back.steady_mps == BASE_SPEED_MPS["walk-back"] and back.accel_s == 0.0
    assert table.warnings == [
        "The motion database measured no 'walk-back' clip; its speed is the built-in 0.9 m/s."]
    assert SpeedTable(None).gait("walk-back", None).steady_mps == 0.9 and SpeedTable(None).warnings == []


def test_plan_durations_come_from_the_table(scheduler: Scheduler):
    story = "He walks to the gate. He waves. He runs to the post."
    plan = scheduler.plan(story, STRAIGHT, gait_speeds=TABLE)
    walk, _, run = plan.segments
    assert walk.end_s - walk.start_s == pytest.approx(12.0 / 1.2, abs=1 / 30)  # the walk row: no run-up
    # after an action the run starts from standing: 0.6 s to cover its first 1.2 m
    assert run.end_s - run.start_s == pytest.approx(0.6 + 10.8 / 2.8, abs=1 / 30)
    assert run.speed_mps == pytest.approx(12.0 / (run.end_s - run.start_s), rel=1e-3)
    assert plan.warnings == []
    # the same story with the built-in constants (no table): 1.3 and 3.0 m/s, no run-up
    old = scheduler.plan(story, STRAIGHT)
    assert old.segments[0].end_s == pytest.approx(12.0 / 1.3, abs=1 / 30)
    assert old.segments[2].end_s - old.segments[2].start_s == pytest.approx(4.0, abs=1 / 30)


def test_a_happy_walk_uses_its_style_row(scheduler: Scheduler):
    plan = scheduler.plan("She walks happily to the gate.", STRAIGHT, gait_speeds=TABLE)
    assert plan.segments[0].style == "happy" and plan.segments[0].end_s == pytest.approx(8.0, abs=1 / 30)


def test_a_stated_duration_picks_the_gait_that_can_meet_it(scheduler: Scheduler):
    plan = scheduler.plan("He walks to the gate in 4 seconds.", STRAIGHT, gait_speeds=TABLE)
    seg = plan.segments[0]
    assert (seg.action, seg.gait, seg.text) == ("run", "run", "run") and seg.end_s == pytest.approx(4.0)
    assert plan.warnings == [
        "segment 0 (walk to the gate): 12.0 m in 4 s needs 3.0 m/s; faster than any walk in the "
        "data (up to 1.9 m/s), so it runs."]
    plan = scheduler.plan("He runs to the gate in 12 seconds.", STRAIGHT, gait_speeds=TABLE)
    assert plan.segments[0].action == "walk" and "slower than any run" in plan.warnings[0]
    plan = scheduler.plan("He walks to the gate in 10 seconds.", STRAIGHT, gait_speeds=TABLE)
    assert plan.segments[0].action == "walk" and plan.warnings == []


def test_a_stated_duration_the_data_cannot_meet_is_a_warning_naming_the_segment(scheduler: Scheduler):
    story = "He waves. Then he runs to the gate in 2 seconds."
    plan = scheduler.plan(story, STRAIGHT, gait_speeds=TABLE)
    seg = plan.segments[1]
    assert seg.action == "dash" and seg.end_s - seg.start_s == pytest.approx(2.0)  # stated: it holds
    assert plan.warnings == [
        "segment 1 (run to the gate): 12.0 m in 2 s needs 6.0 m/s; the fastest dash in the data is 4.1 m/s."]


def test_post_plan_takes_the_table():
    client = TestClient(create_app(Scheduler()))
    body = {"story": "He runs to the gate.", "scene": STRAIGHT}
    plain = client.post("/v1/plan", json=body).json()
    measured = client.post("/v1/plan", json={**body, "gait_speeds": TABLE}).json()
    assert plain["duration_s"] == pytest.approx(4.0)
    assert measured["duration_s"] == pytest.approx(0.6 + 10.8 / 2.8, abs=1 / 30)
    bad = client.post("/v1/plan", json={**body, "gait_speeds": [{**TABLE[0], "steady_mps": -1}]})
    assert bad.status_code == 422 and bad.json()["error"]["field"].startswith("gait_speeds")


def test_the_real_table_times_the_example_runs_slower_than_the_constants(scheduler: Scheduler, motion_db, park):
    plan = scheduler.plan("He runs to the oak tree. He dashes to the gate.", park,
                          gait_speeds=motion_db.gait_speeds["rows"])
    old = scheduler.plan("He runs to the oak tree. He dashes to the gate.", park)
    assert [s.action for s in plan.segments] == ["run", "dash"]
    for new, before in zip(plan.segments, old.segments, strict=True):
        assert new.speed_mps < before.speed_mps  # the clips run at ~2.8 m/s and dash at ~3.4, not 3 and 5
    assert plan.warnings == []
