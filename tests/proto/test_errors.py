"""proto.v1.errors: the one stage error, its envelope and the one field-path format."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from pydantic import TypeAdapter, ValidationError

from proto.v1.common import ErrorEnvelope
from proto.v1.errors import StageError, error_envelope, field_path, validation_error
from proto.v1.jobs import JobCreate
from proto.v1.plan import Scene


@pytest.mark.parametrize(
    ("loc", "prefix", "path"),
    [
        (("body", "scene", "locations", 2, "position"), "", "scene.locations[2].position"),
        (("query", "start"), "", "start"),
        (("path", "clip_id"), "", "clip_id"),
        # a field named like a request part is still a field past the first place
        (("body", "plan", "segments", 0, "path", 3), "", "plan.segments[0].path[3]"),
        (("bounds", "min", 0), "scene", "scene.bounds.min[0]"),
        (("obstacles", 1, "circle", "radius"), "scene", "scene.obstacles[1].radius"),
        (("body", "JobCreateBatch", "batch", 3, "story"), "", "batch[3].story"),
        (("body", "function-after[check(), GenerateRequest]", "story"), "", "story"),
        ((), "", None),
        (("body",), "", None),
        ((), "scene", "scene"),
    ],
)
def test_field_path(loc: tuple, prefix: str, path: str | None) -> None:
    assert field_path(loc, prefix) == path


def test_obstacle_tags_come_from_the_union() -> None:
    # A new obstacle kind must not appear in field paths: its tag is a union label, not a field.
    scene = {"name": "s", "bounds": {"min": [0, 0], "max": [5, 5]}, "start": {"position": [1, 1]},
             "locations": [{"name": "a", "position": [2, 2]}], "obstacles": [{"kind": "polygon", "points": "x"}]}
    with pytest.raises(ValidationError) as info:
        Scene.model_validate(scene)
    assert validation_error(info.value.errors(), "scene").field == "scene.obstacles[0].points"


def test_validation_error_of_a_real_model() -> None:
    with pytest.raises(ValidationError) as info:
        batch = [{"story": "x", "scene_name": "park"}] * 3 + [{"scene_name": "park"}]
        TypeAdapter(JobCreate).validate_python({"batch": batch})
    err = validation_error(info.value.errors())
    assert (err.status, err.type, err.field) == (422, "validation_error", "batch[3].story")
    assert err.message.startswith("batch[3].story: ")
    assert validation_error([]).field is None


def test_stage_error_envelope_is_the_proto_shape() -> None:
    class Late(StageError):
        status = 503
        type = "not_ready"

    err = Late("still loading", retry_after_s=2.2)
    envelope = err.envelope()
    assert envelope == {"error": {"type": "not_ready", "message": "still loading", "field": None}}
    assert ErrorEnvelope.model_validate(envelope).error == err.body()
    assert err.headers() == {"Retry-After": "3"}
    assert StageError("x", "story", status=413, type="story_too_long").envelope()["error"]["type"] == "story_too_long"
    assert StageError("x").headers() == {} and StageError("x", retry_after_s=0.1).headers() == {"Retry-After": "1"}
    assert error_envelope("unauthorized", "token", "Authorization") == {
        "error": {"type": "unauthorized", "message": "token", "field": "Authorization"}}


def _hand_built_envelopes(root: Path) -> list[str]:
    """`{"error": {...}}` dict literals in the runtime packages' code (docstrings do not count)."""
    found = []
    for package in ("proto", "services", "gateway", "storymotion"):
        for path in sorted((root / package).rglob("*.py")):
            if "training" in path.parts:
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Dict) and any(
                    isinstance(k, ast.Constant) and k.value == "error" and isinstance(v, ast.Dict)
                    for k, v in zip(node.keys, node.values, strict=True)
                ):
                    found.append(f"{path.relative_to(root)}:{node.lineno}")
    return found


def test_no_error_envelope_is_built_by_hand(tmp_path: Path) -> None:
    assert _hand_built_envelopes(Path(__file__).resolve().parents[2]) == []
    # the check sees one where there is one
    (tmp_path / "gateway").mkdir()
    (tmp_path / "gateway" / "x.py").write_text('E = {"error": {"type": "t", "message": "m", "field": None}}\n')
    assert _hand_built_envelopes(tmp_path) == ["gateway/x.py:1"]
