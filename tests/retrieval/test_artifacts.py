"""Artifacts are built once per database version and rebuilt when the version changes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from services.retrieval.domain.artifacts import ArtifactError, load_artifacts
from services.retrieval.domain.features import NFEATURES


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


@pytest.mark.slow
def test_build_then_rebuild_on_a_new_version(motion_db, matcher, tmp_path) -> None:
    out = tmp_path / "retrieval"
    store = load_artifacts(motion_db, out, matcher.text.model, epochs=1)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["db_version"] == motion_db.version
    np.testing.assert_allclose(store.features[:, :45], matcher.store.features[:, :45], atol=1e-5)  # hand-made part
    stamp = (out / "features.npy").stat().st_mtime_ns
    load_artifacts(motion_db, out, matcher.text.model, epochs=1)
    assert (out / "features.npy").stat().st_mtime_ns == stamp  # same version: reused
    manifest["db_version"] = "another"
    (out / "manifest.json").write_text(json.dumps(manifest))
    load_artifacts(motion_db, out, matcher.text.model, epochs=1)
    assert (out / "features.npy").stat().st_mtime_ns != stamp
