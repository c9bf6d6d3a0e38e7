"""Fixtures: the full database and one matcher loaded from its saved artifacts (shared); a small
database for the slow tests' quick modes."""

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


@pytest.fixture(scope="session")
def small_db(mocap_dir, tmp_path_factory):
    """A six-clip database built from a copy of dataset-1 (the slow tests' quick mode: seconds, not minutes)."""
    from motiondb import open_database
    from motiondb.build import build_database
    from motiondb.sources import list_sources
    from tests.motiondb.test_build import make_bandai_copy

    tmp = tmp_path_factory.mktemp("small-db")
    build_database(list_sources(make_bandai_copy(mocap_dir, tmp / "src"), tmp / "cache"), tmp / "db", workers=1)
    return open_database(tmp / "db")


# A slow test's two sizes: the full one (pytest -m slow, make test-all) and its quick mode on a
# small input, which make test runs so that the test cannot rot unnoticed.
SIZES = [pytest.param("quick", id="quick"), pytest.param("full", id="full", marks=pytest.mark.slow)]
