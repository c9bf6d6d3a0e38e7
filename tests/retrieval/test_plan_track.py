"""Plan validation (each bad input names its field) and per-frame resampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from proto.v1.plan import Plan, Segment
from services.retrieval.domain.plan_track import PlanError, plan_track


def _plan(segments: list[Segment], duration: float | None = None) -> Plan:
    duration = segments[-1].end_s if duration is None else duration
    return Plan(
        scene="test", duration_s=duration, backend="rules", start_position=[0, 0], start_facing=0.0, segments=segments
    )


def _walk(start: float, end: float, speed: float = 1.0, fps: float = 30.0, text: str = "walk") -> Segment:
    n = int(round((end - start) * fps)) + 1
    z = speed * (start + np.arange(n) / fps)
    return Segment(
        index=0,
        text=text,
        kind="locomotion",
        action="walk",
        start_s=start,
        end_s=end,
        path=[[0.0, float(v)] for v in z],
        facing=[0.0] * n,
        duration_source="path",
    )


def _act(start: float, end: float, text: str = "wave the right hand", at=(1.0, 2.0)) -> Segment:
    return Segment(
        index=1,
        text=text,
        kind="action",
        action="wave",
        start_s=start,
        end_s=end,
        path=[list(at)],
        facing=[90.0],
        duration_source="default",
    )


def test_frames_cover_the_plan_and_follow_the_path() -> None:
    track = plan_track(_plan([_walk(0, 2), _act(2, 3.5)]))
    assert track.nframes == 105
    assert [(s.first, s.stop) for s in track.segments] == [(0, 60), (60, 105)]
    np.testing.assert_allclose(track.positions[30], [0, 1.0], atol=1e-9)
    np.testing.assert_allclose(track.positions[80], [1.0, 2.0])
    assert track.facing_at(80) == pytest.approx(90.0)


def test_a_path_at_another_rate_is_resampled_to_30_fps() -> None:
    plan = _plan([_walk(0, 2, fps=10)])
    plan = plan.model_copy(update={"fps": 10.0})
    track = plan_track(plan)
    assert track.nframes == 60
    np.testing.assert_allclose(track.positions[:, 1], np.arange(61) / 30, atol=1e-9)


def test_missing_facing_comes_from_the_tangent() -> None:
    seg = _walk(0, 1).model_copy(update={"path": [[float(i) / 30, 0.0] for i in range(31)], "facing": []})
    track = plan_track(_plan([seg]))
    assert track.facing_at(10) == pytest.approx(90.0)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda p: p.segments[0].__dict__.update(text="  "), "plan.segments[0].text"),
        (lambda p: p.segments[0].__dict__.update(text="walk " * 100), "plan.segments[0].text"),
        (lambda p: p.segments[0].__dict__.update(path=[[math.nan, 0.0]] * 61), "plan.segments[0].path"),
        (lambda p: p.segments[0].__dict__.update(path=[[0.0, math.inf]] * 61), "plan.segments[0].path"),
        (lambda p: p.segments[0].__dict__.update(end_s=0.0), "plan.segments[0].end_s"),
        (lambda p: p.segments[0].__dict__.update(start_s=1.0, end_s=0.5), "plan.segments[0].end_s"),
        (lambda p: p.__dict__.update(duration_s=0.0), "plan.duration_s"),
        (lambda p: p.__dict__.update(duration_s=-3.0), "plan.duration_s"),
        (lambda p: p.__dict__.update(duration_s=math.nan), "plan.duration_s"),
        (lambda p: p.__dict__.update(duration_s=5.0), "plan.duration_s"),
        (lambda p: p.__dict__.update(segments=[]), "plan.segments"),
        (lambda p: p.segments[0].__dict__.update(facing=[math.nan] * 61), "plan.segments[0].facing"),
    ],
)
def test_bad_plans_name_the_field(mutate, field: str) -> None:
    plan = _plan([_walk(0, 2)])
    mutate(plan)
    with pytest.raises(PlanError) as err:
        plan_track(plan)
    assert err.value.field == field
    assert err.value.message


def test_a_gap_between_segments_is_rejected() -> None:
    with pytest.raises(PlanError) as err:
        plan_track(_plan([_walk(0, 2), _act(2.5, 3.5)]))
    assert err.value.field == "plan.segments[1].start_s"


def test_an_over_long_plan_is_rejected() -> None:
    with pytest.raises(PlanError) as err:
        plan_track(_plan([_walk(0, 2)]), max_duration_s=1.0)
    assert err.value.field == "plan.duration_s"
