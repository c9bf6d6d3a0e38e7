"""Shared fixtures: where the real mocap and the built database are."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
MOCAP = Path(os.environ.get("STORYMOTION_MOCAP", REPO.parent / "shared" / "mocap"))
DB_DIR = Path(os.environ.get("STORYMOTION_DB_DIR", REPO / ".cache" / "storymotion" / "db"))


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    if not (MOCAP / "bandai-1" / "data").is_dir():
        pytest.skip(f"real mocap not found at {MOCAP} (set STORYMOTION_MOCAP)")
    return MOCAP


@pytest.fixture(scope="session")
def bandai1_files(mocap_dir: Path) -> list[Path]:
    return sorted((mocap_dir / "bandai-1" / "data").glob("*.bvh"))


@pytest.fixture(scope="session")
def motion_db():
    """The full motion database (built by `make db`, which `make test` runs first)."""
    from motiondb import open_database
    from motiondb.database import DatabaseError

    try:
        return open_database(DB_DIR)
    except DatabaseError as exc:
        pytest.skip(f"{exc}")
