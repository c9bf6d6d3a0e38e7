"""ClipRef.rate: a retimed pick names one output frame per frame_transforms row, serialises
as before when it has no rate, and a rate without its rows (or running past stop) is refused."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from proto.v1.common import ClipRef


def _ref(**kw) -> ClipRef:
    return ClipRef(db_version="x", clip_id=3, start=10, **kw)


def test_a_clip_at_its_own_speed_serialises_without_a_rate() -> None:
    ref = _ref(stop=25)
    assert "rate" not in json.loads(ref.model_dump_json()) and ref.nframes == 15


def test_a_retimed_clip_plays_one_frame_per_transform_row() -> None:
    ref = _ref(stop=22, rate=0.8, frame_transforms=[(0.0, 0.0, 0.0)] * 15)
    assert ref.nframes == 15 and json.loads(ref.model_dump_json())["rate"] == 0.8
    assert ClipRef.model_validate_json(ref.model_dump_json()) == ref


@pytest.mark.parametrize(("fields", "why"), [
    ({"stop": 22, "rate": 0.8}, "needs frame_transforms"),
    ({"stop": 20, "rate": 1.3, "frame_transforms": [(0.0, 0.0, 0.0)] * 15}, "past stop 20"),
    ({"stop": 22, "rate": 0.0, "frame_transforms": [(0.0, 0.0, 0.0)] * 15}, "greater than 0"),
])
def test_a_rate_without_its_frames_is_refused(fields: dict, why: str) -> None:
    with pytest.raises(ValidationError, match=why):
        _ref(**fields)
