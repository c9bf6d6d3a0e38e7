"""The Scene JSON Schema matches the pydantic model; every example scene and story plans."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from pydantic import ValidationError

from proto.v1.plan import Scene
from services.scheduler.domain import Scheduler
from services.scheduler.schema import SCHEMA_PATH, scene_json_schema

REPO = Path(__file__).resolve().parents[2]
SCENES = sorted((REPO / "examples" / "scenes").glob("*.json"))
STORIES = sorted((REPO / "examples" / "stories").glob("*.txt"))


def test_checked_in_schema_is_generated_from_the_model():
    on_disk = json.loads(SCHEMA_PATH.read_text())
    assert on_disk == scene_json_schema(), "run: python -m services.scheduler.schema"


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_example_scenes_validate_with_both(path):
    data = json.loads(path.read_text())
    jsonschema.validate(data, json.loads(SCHEMA_PATH.read_text()))
    Scene.model_validate(data)


BROKEN = [
    {"name": "x"},
    {"name": "x", "bounds": {"min": [0, 0], "max": [1, 1]}, "start": {"position": [0.5, 0.5]},
     "locations": [{"name": "a", "position": [0.5]}]},
    {"name": "x", "bounds": {"min": [0, 0], "max": [1, 1]}, "start": {"position": [0.5, 0.5]},
     "locations": [{"name": "a", "position": [0.5, 0.5]}], "obstacles": [{"kind": "square"}]},
    {"name": "x", "bounds": {"min": [0, 0], "max": [1, 1]}, "start": {"position": [0.5, 0.5]},
     "locations": [{"name": "a", "position": [0.5, 0.5]}], "colour": "red"},
    {"name": "x", "bounds": {"min": [0, 0], "max": [1, 1]}, "start": {"position": [0.5, 0.5]},
     "locations": [{"name": "a", "position": [0.5, 0.5]}],
     "obstacles": [{"kind": "circle", "center": [0, 0], "radius": 0}]},
]


@pytest.mark.parametrize("data", BROKEN)
def test_schema_and_model_agree_on_broken_scenes(data):
    schema = json.loads(SCHEMA_PATH.read_text())
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema)
    with pytest.raises(ValidationError):
        Scene.model_validate(data)


def _scene_for(story: Path) -> Path:
    return REPO / "examples" / "scenes" / f"{story.stem.split('-')[0]}.json"


@pytest.mark.parametrize("story", STORIES, ids=[p.stem for p in STORIES])
def test_example_stories_plan(scheduler: Scheduler, story):
    plan = scheduler.plan(story.read_text(), json.loads(_scene_for(story).read_text()))
    assert len(plan.segments) >= 6
    kinds = {s.action for s in plan.segments}
    assert kinds & {"walk", "run", "dash"} and len(kinds) >= 4


def test_demo_story_is_about_a_minute(scheduler: Scheduler):
    story = REPO / "examples" / "stories" / "park.txt"
    plan = scheduler.plan(story.read_text(), json.loads(_scene_for(story).read_text()))
    assert 50.0 <= plan.duration_s <= 75.0
    actions = [s.action for s in plan.segments if s.kind == "action"]
    assert {"wave-right-hand", "bow", "kick", "punch"} <= set(actions) and any("dance" in a for a in actions)
    assert len({s.location for s in plan.segments}) >= 4
