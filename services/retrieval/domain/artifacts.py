"""Derived artifacts of the retrieval service, built once per database version.

<db_dir>/retrieval/ (or RetrievalSettings.retrieval_artifacts):
    manifest.json              db_version, artifact format, feature layout, normalisation
                               summary, autoencoder training report
    captions.json              distinct captions (sorted)
    caption_embeddings.npy     (C, 384) float32 unit vectors, row i = captions[i]
    caption_queries.npy        (C, 384) the same, each caption encoded alone as a query is
                               (text_index.TextIndex answers those queries without the model)
    features.npy               (N, NFEATURES) float32 raw features (features.py layout)
    valid.npy                  (N,) bool: frame may start a pick
    character.npy              (N, 3) float32: origin x, origin z (metres), facing (degrees)
    normalisation.npz          mean (D,), scale (D,) float32
    autoencoder.pt             learned-feature checkpoint (autoencoder.py), with db_version
Everything is rebuilt when the manifest's db_version or format differs from the database's.
Loading is a few memory-mapped .npy reads.

The autoencoder ships trained for the Bandai database (services/retrieval/checkpoints/, with
its card): a first build on a database of that skeleton encodes with it instead of training
(about 100 s on 2 cores). Another skeleton, or `storymotion train features`, trains one, with a
progress bar (services/retrieval/training). The autoencoder (torch) is imported by the functions that build, never by
loading: a start with built artifacts does not pay torch's import.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from runtime.text_encoder import encode_queries, encode_texts
from services.retrieval.domain.features import (
    LAYOUT,
    LEARNED_COLUMNS,
    NFEATURES,
    character_frames,
    handcrafted_features,
    normalisation,
)
from services.retrieval.domain.text_index import distinct_captions

if TYPE_CHECKING:
    from motiondb.database import MotionDatabase

log = logging.getLogger("storymotion.retrieval.artifacts")

FORMAT = 1
SHIPPED_AUTOENCODER = Path(__file__).resolve().parents[1] / "checkpoints" / "autoencoder.pt"


class ArtifactError(RuntimeError):
    """Artifacts are missing or stale and may not be built here."""


@dataclass(frozen=True)
class FeatureStore:
    """The loaded artifacts (arrays may be memory-mapped, read-only)."""

    path: Path
    db_version: str
    captions: list[str]
    caption_embeddings: np.ndarray  # (C, 384)
    features: np.ndarray  # (N, D) raw
    valid: np.ndarray  # (N,) bool
    origin: np.ndarray  # (N, 2) metres
    facing: np.ndarray  # (N,) degrees
    mean: np.ndarray  # (D,)
    scale: np.ndarray  # (D,)
    manifest: dict
    caption_queries: np.ndarray | None = None  # (C, 384), each caption encoded alone


def _manifest_ok(path: Path, db_version: str) -> bool:
    file = path / "manifest.json"
    if not file.exists():
        return False
    manifest = json.loads(file.read_text())
    return (
        manifest.get("db_version") == db_version
        and manifest.get("format") == FORMAT
        and manifest.get("nfeatures") == NFEATURES
    )


def shipped_autoencoder(db: MotionDatabase, file: Path = SHIPPED_AUTOENCODER) -> dict | None:
    """The committed checkpoint if it fits this database's skeleton (joint names and window size)."""
    if not file.exists():
        return None
    from services.retrieval.domain.autoencoder import load_checkpoint

    checkpoint = load_checkpoint(file)
    if list(checkpoint.get("joint_names") or []) != list(db.skeleton.joint_names):
        return None
    if checkpoint.get("ninputs") != checkpoint.get("window", 0) * db.skeleton.njoints * 3:
        return None
    return checkpoint


def autoencoder_for(db: MotionDatabase, path: Path, *, epochs: int = 6, retrain: bool = False,
                    shipped: Path = SHIPPED_AUTOENCODER) -> dict:
    """The checkpoint to encode with: this folder's (same database), else the shipped one (same
    skeleton), else one trained now (or always with `retrain`)."""
    from services.retrieval.domain.autoencoder import load_checkpoint

    ckpt_file = path / "autoencoder.pt"
    if not retrain:
        local = load_checkpoint(ckpt_file) if ckpt_file.exists() else None
        if local is not None and local.get("db_version") == db.version:
            return local
        checkpoint = shipped_autoencoder(db, shipped)
        if checkpoint is not None:
            path.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(shipped, ckpt_file)
            card = shipped.parent / "card.json"
            report = json.loads(card.read_text()).get("training", {}) if card.exists() else {}
            (path / "autoencoder.json").write_text(json.dumps(
                {**report, "db_version": checkpoint["db_version"], "source": str(shipped)}, indent=1))
            log.info("matching autoencoder: the shipped one (trained on database %s)", checkpoint["db_version"])
            return checkpoint
    log.warning("training the matching autoencoder on database %s (%d epochs, about 100 s on 2 cores)%s",
                db.version, epochs, "" if retrain else ": the shipped one does not fit this skeleton")
    from services.retrieval.training import autoencoder as training  # torch, and only for another skeleton

    training.train_features(db, path, epochs=epochs)
    return load_checkpoint(ckpt_file)


def build_artifacts(db, path: Path, text_model, *, epochs: int = 6, retrain: bool = False) -> dict:  # noqa: ANN001
    """Compute and save every artifact for this database; returns the manifest."""
    t0 = time.perf_counter()
    path.mkdir(parents=True, exist_ok=True)
    captions, _, _ = distinct_captions(db.clips)
    (path / "captions.json").write_text(json.dumps(captions, indent=0))
    np.save(path / "caption_embeddings.npy", encode_texts(text_model, captions))
    np.save(path / "caption_queries.npy", encode_queries(text_model, captions))
    log.info("embedded %d captions (%.1f s)", len(captions), time.perf_counter() - t0)

    origin, facing = character_frames(db)
    features, valid = handcrafted_features(db, origin, facing)
    from services.retrieval.domain.autoencoder import encode_all

    checkpoint = autoencoder_for(db, path, epochs=epochs, retrain=retrain)
    features[:, LEARNED_COLUMNS] = encode_all(db, origin, facing, checkpoint)
    mean, scale = normalisation(features, valid)
    np.save(path / "features.npy", features)
    np.save(path / "valid.npy", valid)
    np.save(path / "character.npy", np.concatenate([origin, facing[:, None]], axis=1).astype(np.float32))
    np.savez(path / "normalisation.npz", mean=mean, scale=scale)
    ae_report_file = path / "autoencoder.json"
    manifest = {
        "format": FORMAT,
        "db_version": db.version,
        "nfeatures": NFEATURES,
        "layout": [{"name": f.name, "group": f.group, "size": f.size} for f in LAYOUT],
        "frames": int(db.nframes),
        "valid_frames": int(valid.sum()),
        "captions": len(captions),
        "autoencoder": json.loads(ae_report_file.read_text()) if ae_report_file.exists() else None,
        "build_seconds": round(time.perf_counter() - t0, 1),
    }
    (path / "manifest.json").write_text(json.dumps(manifest, indent=1))
    log.info("retrieval artifacts built in %.1f s at %s", time.perf_counter() - t0, path)
    return manifest


def load_artifacts(db, path: Path, text_model, *, build_if_missing: bool = True, epochs: int = 6) -> FeatureStore:  # noqa: ANN001
    """Open the artifacts for this database version, building them first when stale."""
    path = Path(path)
    if not _manifest_ok(path, db.version):
        if not build_if_missing:
            raise ArtifactError(
                f"retrieval artifacts at {path} are missing or not for database {db.version} "
                "(run `storymotion train features`)"
            )
        build_artifacts(db, path, text_model, epochs=epochs)
    manifest = json.loads((path / "manifest.json").read_text())
    character = np.load(path / "character.npy")
    queries_file = path / "caption_queries.npy"
    if queries_file.exists():
        caption_queries = np.load(queries_file)
    else:  # artifacts of an older build: encode them once (this loads the text model), keep them if we may
        caption_queries = encode_queries(text_model, json.loads((path / "captions.json").read_text()))
        try:
            np.save(queries_file, caption_queries)
        except OSError:
            pass
    norm = np.load(path / "normalisation.npz")
    return FeatureStore(
        path=path,
        db_version=db.version,
        captions=json.loads((path / "captions.json").read_text()),
        caption_embeddings=np.load(path / "caption_embeddings.npy"),
        features=np.load(path / "features.npy", mmap_mode="r"),
        valid=np.load(path / "valid.npy"),
        origin=character[:, :2].astype(np.float64),
        facing=character[:, 2].astype(np.float64),
        mean=norm["mean"],
        scale=norm["scale"],
        manifest=manifest,
        caption_queries=caption_queries,
    )
