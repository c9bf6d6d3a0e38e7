"""proto.v1.errors: the one stage error, its envelope and the one field-path format."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from pydantic import TypeAdapter, ValidationError

from motioncore.budget import BudgetExceeded
from proto.v1.common import ErrorEnvelope
from proto.v1.errors import (
    KINDS,
    DeadlineExceeded,
    InBandError,
    InternalError,
    NotFound,
    StageError,
    StageUnavailable,
    error_envelope,
    field_path,
    received_error,
    stage_error,
    validation_error,
)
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


# --- the kinds: one type, one status, wherever a type is written ------------------------------

def _written_statuses(root: Path) -> dict[str, set[tuple[int, str]]]:
    """error type -> {(status, where)} for every class that sets both `type` and `status` and
    every call that passes both as constants, in the runtime packages."""
    found: dict[str, set[tuple[int, str]]] = {}
    for package in ("proto", "services", "gateway", "storymotion", "motioncore", "motiondb", "evaluation"):
        for path in sorted((root / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                values: dict[str, object] = {}
                if isinstance(node, ast.ClassDef):
                    for stmt in node.body:
                        target = stmt.targets[0] if isinstance(stmt, ast.Assign) else getattr(stmt, "target", None)
                        value = getattr(stmt, "value", None)
                        if isinstance(target, ast.Name) and isinstance(value, ast.Constant):
                            values[target.id] = value.value
                elif isinstance(node, ast.Call):
                    values = {k.arg: k.value.value for k in node.keywords if isinstance(k.value, ast.Constant)}
                if isinstance(values.get("type"), str) and isinstance(values.get("status"), int):
                    where = f"{path.relative_to(root)}:{node.lineno}"
                    found.setdefault(str(values["type"]), set()).add((int(str(values["status"])), where))
    return found


def _disagreements(root: Path) -> dict[str, list[tuple[int, str]]]:
    kinds = {kind.type: kind.status for kind in KINDS}
    return {
        type_: sorted(uses) for type_, uses in _written_statuses(root).items()
        if len({status for status, _ in uses} | ({kinds[type_]} if type_ in kinds else set())) > 1
    }


def test_each_error_type_has_one_status(tmp_path: Path) -> None:
    assert len({kind.type for kind in KINDS}) == len(KINDS)
    assert _disagreements(Path(__file__).resolve().parents[2]) == {}
    # the check sees a type written with two statuses, and a kind's type with another status
    (tmp_path / "gateway").mkdir()
    (tmp_path / "gateway" / "x.py").write_text(
        'A = E("m", status=413, type="too_big")\nB = E("m", status=422, type="too_big")\n'
        'class Late(E):\n    type = "not_ready"\n    status = 500\n')
    assert set(_disagreements(tmp_path)) == {"too_big", "not_ready"}


@pytest.mark.parametrize("kind", KINDS, ids=[kind.type for kind in KINDS])
def test_a_reported_error_is_read_back_as_its_kind(kind: type[StageError]) -> None:
    sent = StageError("m", "f", status=kind.status, type=kind.type)
    line = InBandError.of(sent).model_dump_json()
    back = InBandError.model_validate_json(line).stage_error()
    assert (back.status, back.type, back.message) == (kind.status, kind.type, "m")
    if kind not in (DeadlineExceeded, StageUnavailable):  # built from other words, never relayed by type
        assert type(back) is kind and back.field == "f"
    # a domain's own type keeps its status
    other = received_error(413, ErrorEnvelope.model_validate(error_envelope("story_too_long", "long")).error)
    assert (type(other), other.status, other.type) == (StageError, 413, "story_too_long")


def test_what_a_stage_reports_for_what_it_raised() -> None:
    known = NotFound("no clip 9", "clip_id")
    assert stage_error(known, "blender") is known
    late = stage_error(BudgetExceeded("matching segment 3"), "retrieval")
    assert isinstance(late, DeadlineExceeded) and late.headers() == {"Retry-After": "5"}
    assert late.message.startswith("the retrieval stage's work (matching segment 3) took longer")
    for bug in (ValueError("row 7 of the private table"), KeyError("secret"), RuntimeError("x")):
        err = stage_error(bug, "scheduler")
        assert (type(err), err.status, err.type) == (InternalError, 500, "internal_error")
        assert err.message == f"Unexpected {type(bug).__name__}."
