"""Artifacts are built once per database version and rebuilt when the version changes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from services.retrieval.domain.artifacts import ArtifactError, load_artifacts
from services.retrieval.domain.features import NFEATURES
from tests.retrieval.conftest import SIZES


def test_missing_artifacts_are_refused_when_building_is_off(motion_db, tmp_path) -> None:
    with pytest.raises(ArtifactError, match="storymotion train features"):
        load_artifacts(motion_db, tmp_path / "none", None, build_if_missing=False)


def test_saved_artifacts_match_the_database(matcher) -> None:
    store = matcher.store
    assert store.manifest["db_version"] == matcher.db.version
    assert store.features.shape == (matcher.db.nframes, NFEATURES)
    assert store.manifest["nfeatures"] == NFEATURES
    assert np.all(np.isfinite(store.mean)) and np.all(store.scale > 0)
    ae = store.manifest["autoencoder"]
    assert ae["db_version"] == matcher.db.version
    assert ae["epochs"][-1]["validation_mse"] < ae["epochs"][0]["validation_mse"]


@pytest.mark.parametrize("size", SIZES)
def test_build_then_rebuild_on_a_new_version(size, request, tmp_path) -> None:
    """full: the whole database (slow); quick: a six-clip one (make test)."""
    out = tmp_path / "retrieval"
    if size == "full":
        db, matcher = request.getfixturevalue("motion_db"), request.getfixturevalue("matcher")
        text_model = matcher.text.model
    else:
        from runtime.text_encoder import LazyTextModel

        db, text_model = request.getfixturevalue("small_db"), LazyTextModel()
    store = load_artifacts(db, out, text_model, epochs=1)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["db_version"] == db.version and store.features.shape == (db.nframes, NFEATURES)
    if size == "full":
        np.testing.assert_allclose(store.features[:, :45], matcher.store.features[:, :45], atol=1e-5)  # hand-made
    stamp = (out / "features.npy").stat().st_mtime_ns
    load_artifacts(db, out, text_model, epochs=1)
    assert (out / "features.npy").stat().st_mtime_ns == stamp  # same version: reused
    manifest["db_version"] = "another"
    (out / "manifest.json").write_text(json.dumps(manifest))
    load_artifacts(db, out, text_model, epochs=1)
    assert (out / "features.npy").stat().st_mtime_ns != stamp
