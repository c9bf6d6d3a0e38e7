"""Caps on the plan and scene a stage reads from its caller: above what the scheduler
makes, refused by the model where the message enters, naming the field."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from proto.v1.errors import validation_error
from proto.v1.plan import MAX_PLAN_SEGMENTS, MAX_SEGMENT_SAMPLES, Plan, PolygonObstacle


def _segment(i: int, samples: int = 1) -> dict:
    return {"index": i, "text": "wave", "kind": "action", "action": "wave", "start_s": float(i),
            "end_s": i + 1.0, "path": [[0.0, 0.0]] * samples, "facing": [0.0] * samples,
            "duration_source": "default"}


def _plan(segments: list[dict]) -> dict:
    return {"scene": "park", "duration_s": float(len(segments)), "backend": "rules", "start_position": [0, 0],
            "start_facing": 0,
            "segments": segments}


@pytest.mark.parametrize(("plan", "field"), [
    (_plan([_segment(0)] * (MAX_PLAN_SEGMENTS + 1)), "segments"),
    (_plan([_segment(0, MAX_SEGMENT_SAMPLES + 1)]), "segments[0].path"),
    (_plan([{**_segment(0), "text": "x" * 20_001}]), "segments[0].text"),
])
def test_a_plan_past_the_caps_is_refused_naming_the_field(plan: dict, field: str) -> None:
    with pytest.raises(ValidationError) as info:
        Plan.model_validate(plan)
    assert validation_error(info.value.errors()).field == field


def test_a_plan_the_scheduler_could_make_passes() -> None:
    assert len(Plan.model_validate(_plan([_segment(i) for i in range(2000)])).segments) == 2000


def test_a_polygon_has_at_most_8192_vertices() -> None:
    PolygonObstacle(kind="polygon", points=[[float(i), float(i % 2)] for i in range(8192)])
    with pytest.raises(ValidationError):
        PolygonObstacle(kind="polygon", points=[[float(i), float(i % 2)] for i in range(8193)])
