"""A plan input timed by the scheduler (services/scheduler/domain/plan_input.py): paths around
obstacles to coordinates, the action's facing, provenance, the timed plan read back as input,
and errors naming `plan.segments[i].<field>`."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from proto.v1.plan import Plan
from proto.v1.plan_input import EXAMPLE, PlanInput
from services.scheduler.domain import Scheduler, SchedulerError
from services.scheduler.domain.geometry import points_clearance
from services.scheduler.domain.obstacles import obstacle_set
from services.scheduler.domain.plan_input import plan_from_input
from services.scheduler.settings import SchedulerSettings
from tests.scheduler.conftest import REPO


def test_the_openapi_example_plans_every_segment_with_its_provenance(scheduler, park) -> None:
    plan = plan_from_input(scheduler, PlanInput.model_validate(EXAMPLE), park)
    Plan.model_validate(plan.model_dump())  # a valid timed plan
    assert [s.source for s in plan.segments] == [f"plan.segments[{i}]" for i in range(5)]
    walk, wave, run, bow, about = plan.segments
    assert walk.path[-1] == [4.0, -6.0] and walk.location is None and walk.duration_source == "path"
    assert wave.kind == "action" and wave.facing == [90.0] and wave.end_s - wave.start_s == pytest.approx(3.0)
    assert run.action == "run" and run.path[-1] == [-8.0, -10.0]
    assert bow.end_s - bow.start_s == pytest.approx(2 * 2.5)  # two repetitions of the default
    assert about.kind == "locomotion" and about.style == "happy" and about.end_s - about.start_s == pytest.approx(4.0)
    for a, b in zip(plan.segments, plan.segments[1:], strict=False):
        assert a.end_s == b.start_s


def test_a_target_behind_an_obstacle_is_reached_around_it(scheduler, park) -> None:
    # from the start (0, -12) to behind the fountain (a disc of 1.5 m at the origin)
    plan = plan_from_input(scheduler, PlanInput.model_validate(
        {"segments": [{"kind": "locomotion", "target": [0.0, 3.0]}]}), park)
    path = np.asarray(plan.segments[0].path)
    from proto.v1.plan import Scene

    clear = points_clearance(path, obstacle_set(Scene.model_validate(park)))
    assert clear.min() > 0.2 and np.allclose(path[-1], [0.0, 3.0])
    straight = np.linalg.norm(path[-1] - path[0])
    assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) > straight  # a detour


def test_a_place_by_name_and_a_stated_start_fill_the_gap(scheduler, park) -> None:
    plan = plan_from_input(scheduler, PlanInput.model_validate({"segments": [
        {"kind": "locomotion", "place": "the old bench"},
        {"kind": "action", "action": "bow", "start_s": 30.0},
    ]}), park)
    assert plan.segments[0].location == "bench"
    fill, bow = plan.segments[1], plan.segments[2]
    assert fill.duration_source == "fill" and bow.start_s == pytest.approx(30.0, abs=1 / 30)
    assert bow.location == "bench" and bow.facing == [270.0]  # the bench's facing


def test_a_story_plan_reads_back_as_a_plan_input(scheduler, park) -> None:
    story = (REPO / "examples" / "stories" / "park.txt").read_text()
    timed = scheduler.plan(story, park)
    as_input = PlanInput.model_validate(timed.model_dump(mode="json"))
    again = plan_from_input(scheduler, as_input, park)
    assert len(as_input.segments) == len(timed.segments)
    assert [s.kind for s in again.segments] == [s.kind for s in timed.segments]
    assert [s.location for s in again.segments] == [s.location for s in timed.segments]
    # and the timed plan made from a plan input reads back too
    PlanInput.model_validate(again.model_dump(mode="json"))


@pytest.mark.parametrize(("segments", "field"), [
    ([{"kind": "locomotion", "target": [6.0, -4.0]}], "plan.segments[0].target"),  # the oak's trunk
    ([{"kind": "action", "action": "bow"}, {"kind": "locomotion", "place": "moon"}], "plan.segments[1].place"),
    ([{"kind": "action", "action": "bow", "duration_s": "until_arrival"}], "plan.segments[0].duration_s"),
    ([{"kind": "action", "action": "bow", "style": "sparkly"}], "plan.segments[0].style"),
    ([{"kind": "locomotion", "action": "bow", "target": [1.0, -8.0]}], "plan.segments[0].action"),
    ([{"kind": "action"}], "plan.segments[0].action"),
])
def test_errors_name_the_segment_and_field(scheduler, park, segments, field) -> None:
    with pytest.raises(SchedulerError) as err:
        plan_from_input(scheduler, PlanInput.model_validate({"segments": segments}), park)
    assert err.value.field == field and err.value.status == 422


def test_more_segments_than_the_limit_and_both_place_and_target(park) -> None:
    small = Scheduler(SchedulerSettings(scheduler_max_segments=3))
    with pytest.raises(SchedulerError) as err:
        plan_from_input(small, PlanInput.model_validate({"segments": [{"kind": "action", "action": "bow"}] * 4}), park)
    assert err.value.field == "plan.segments"
    with pytest.raises(ValidationError) as bad:
        PlanInput.model_validate({"segments": [{"kind": "locomotion", "place": "bench", "target": [1.0, 1.0]}]})
    assert bad.value.errors()[0]["loc"] == ("segments", 0)
