"""Fixtures: the full database and one matcher loaded from its saved artifacts (shared)."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="session")
def retrieval_settings(motion_db):
    from services.retrieval.settings import RetrievalSettings

    settings = RetrievalSettings(db_dir=motion_db.path, retrieval_build_if_missing=False)
    manifest = settings.artifacts_dir() / "manifest.json"
    if not manifest.exists() or json.loads(manifest.read_text()).get("db_version") != motion_db.version:
        pytest.skip(
            f"retrieval artifacts for database {motion_db.version} not built at {settings.artifacts_dir()} "
            "(run `storymotion train features`, about 2 minutes)"
        )
    return settings


@pytest.fixture(scope="session")
def matcher(motion_db, retrieval_settings):
    from services.retrieval.domain import load_matcher

    return load_matcher(motion_db, retrieval_settings)
