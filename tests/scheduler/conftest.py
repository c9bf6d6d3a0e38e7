"""Scheduler test fixtures: example scenes, the story set, a shared Scheduler."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.scheduler.domain import Scheduler

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "examples" / "scenes"
DATA = Path(__file__).resolve().parent / "data"


def load_scene_dict(name: str) -> dict:
    return json.loads((SCENES / f"{name}.json").read_text())


@pytest.fixture(scope="session")
def scheduler() -> Scheduler:
    return Scheduler()


@pytest.fixture()
def park() -> dict:
    return load_scene_dict("park")


@pytest.fixture()
def plaza() -> dict:
    return load_scene_dict("plaza")


@pytest.fixture(scope="session")
def stories() -> list[dict]:
    return json.loads((DATA / "stories.json").read_text())["stories"]


@pytest.fixture()
def walled() -> dict:
    """A scene whose 'vault' is enclosed by walls (unreachable) and whose 'yard' is open."""
    return {
        "name": "walled", "bounds": {"min": [-10, -10], "max": [10, 10]},
        "start": {"position": [-8, -8], "facing": 0},
        "locations": [
            {"name": "vault", "position": [5, 5]},
            {"name": "yard", "position": [-5, 5]},
        ],
        "obstacles": [
            {"kind": "polygon", "points": [[2, 2], [8, 2], [8, 2.5], [2, 2.5]]},
            {"kind": "polygon", "points": [[2, 7.5], [8, 7.5], [8, 8], [2, 8]]},
            {"kind": "polygon", "points": [[2, 2], [2.5, 2], [2.5, 8], [2, 8]]},
            {"kind": "polygon", "points": [[7.5, 2], [8, 2], [8, 8], [7.5, 8]]},
        ],
    }
