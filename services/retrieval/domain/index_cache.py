"""The matcher's arrays and FAISS indexes, derived once and memory-mapped afterwards.

From the artifacts (raw features, normalisation) and the config (weight profiles, index
stride, action window) the matcher needs: the z-scored features (N, D), the clips' mean
descriptors (C, D), and per kind a FAISS IVF index of the weighted features of the frames a
pick may start at, plus one over the trajectory columns. Computing them took seconds and
about 400 MB at every start; they are now written once under

    <artifacts>/derived/<key>/   normalised.npy  descriptors.npy  <kind>.ivf  <kind>_start.ivf

(key: a hash of everything they depend on; the three most recently used sets are kept, for
processes with other configs sharing the folder) and opened memory-mapped: numpy's mmap_mode and
FAISS's IO_FLAG_MMAP (the inverted lists stay on disk; pages are read as searches touch
them, and shared by every process on the machine). Outputs are bit-identical to computing
them in memory, which is what happens when the artifacts folder is read-only.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import faiss
import numpy as np

from services.retrieval.domain.search import FeatureIndex

log = logging.getLogger("storymotion.retrieval.index_cache")

VERSION = 1
KEEP = 3  # derived sets kept per artifacts folder (processes with other configs share it), newest used first


@dataclass
class MatchingArrays:
    normalised: np.ndarray  # (N, D) float32 z-scored features (memory-mapped when cached)
    descriptors: np.ndarray  # (C, D) float64 mean z-scored features per clip
    indexes: dict[str, FeatureIndex]
    start_indexes: dict[str, FeatureIndex]
    cached: bool  # loaded from (or written to) derived/


def derived_key(store, weights: dict[str, np.ndarray], allowed: dict[str, np.ndarray],  # noqa: ANN001
                trajectory_columns: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"version": VERSION, "db": store.db_version, "format": store.manifest.get("format"),
                         "built": store.manifest.get("build_seconds"), "frames": int(store.features.shape[0])},
                        sort_keys=True).encode())
    for arr in (store.mean, store.scale, np.asarray(trajectory_columns)):
        h.update(np.ascontiguousarray(arr).tobytes())
    for kind in sorted(weights):
        h.update(kind.encode())
        h.update(np.ascontiguousarray(weights[kind], dtype=np.float64).tobytes())
        h.update(np.packbits(allowed[kind]).tobytes())
    features_file = Path(store.path) / "features.npy"
    if features_file.exists():
        st = features_file.stat()
        h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
    return h.hexdigest()[:16]


def _compute(db, store, weights, allowed, trajectory_columns, clip_start, clip_stop):  # noqa: ANN001, ANN202
    features = np.asarray(store.features, dtype=np.float32)
    normalised = ((features - store.mean[None, :]) / store.scale[None, :]).astype(np.float32)  # (N, D)
    sums = np.add.reduceat(normalised.astype(np.float64), clip_start, axis=0)
    descriptors = sums / np.maximum(clip_stop - clip_start, 1)[:, None]
    indexes, start_indexes = {}, {}
    for kind in weights:
        frames = np.flatnonzero(allowed[kind])
        w = weights[kind]
        indexes[kind] = FeatureIndex(normalised[frames] * w[None, :], frames, db.frame_clip, db.nclips)
        start_indexes[kind] = FeatureIndex(normalised[frames][:, trajectory_columns] * w[trajectory_columns][None, :],
                                           frames, db.frame_clip, db.nclips)
    return normalised, descriptors, indexes, start_indexes


def _prune(root: Path) -> None:
    """Keep the KEEP most recently used sets (and no half-written one older than an hour)."""
    sets = sorted((d for d in root.iterdir() if d.is_dir() and (d / "done").exists()),
                  key=lambda d: (d / "done").stat().st_mtime, reverse=True)
    for old in sets[KEEP:]:
        shutil.rmtree(old, ignore_errors=True)
    for tmp in root.glob(".tmp-*"):
        if tmp.stat().st_mtime < time.time() - 3600:
            shutil.rmtree(tmp, ignore_errors=True)


def _load(folder: Path, db, weights, allowed) -> MatchingArrays:  # noqa: ANN001
    indexes, start_indexes = {}, {}
    for kind in weights:
        frames = np.flatnonzero(allowed[kind])
        indexes[kind] = FeatureIndex.load(folder / f"{kind}.ivf", frames, db.frame_clip, db.nclips)
        start_indexes[kind] = FeatureIndex.load(folder / f"{kind}_start.ivf", frames, db.frame_clip, db.nclips)
    return MatchingArrays(np.load(folder / "normalised.npy", mmap_mode="r"),
                          np.load(folder / "descriptors.npy", mmap_mode="r"), indexes, start_indexes, cached=True)


def matching_arrays(db, store, weights: dict[str, np.ndarray], allowed: dict[str, np.ndarray],  # noqa: ANN001
                    trajectory_columns: np.ndarray, clip_start: np.ndarray, clip_stop: np.ndarray) -> MatchingArrays:
    """The arrays and indexes, from derived/<key>/ when there, else computed (and saved if writable)."""
    root = Path(store.path) / "derived"
    folder = root / derived_key(store, weights, allowed, trajectory_columns)
    if (folder / "done").exists():
        try:
            arrays = _load(folder, db, weights, allowed)
            try:
                os.utime(folder / "done")  # most recently used: pruned last
            except OSError:
                pass
            return arrays
        except (OSError, RuntimeError, ValueError) as exc:  # a damaged cache: rebuild it
            log.warning("derived matching arrays at %s unreadable (%s); recomputing", folder, exc)
    normalised, descriptors, indexes, start_indexes = _compute(db, store, weights, allowed, trajectory_columns,
                                                               clip_start, clip_stop)
    computed = MatchingArrays(normalised, descriptors, indexes, start_indexes, cached=False)
    del normalised, descriptors, indexes, start_indexes
    try:
        root.mkdir(exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
        np.save(tmp / "normalised.npy", computed.normalised)
        np.save(tmp / "descriptors.npy", computed.descriptors)
        for kind in weights:
            faiss.write_index(computed.indexes[kind].index, str(tmp / f"{kind}.ivf"))
            faiss.write_index(computed.start_indexes[kind].index, str(tmp / f"{kind}_start.ivf"))
        (tmp / "done").write_text(json.dumps({"version": VERSION, "db_version": store.db_version}))
        os.replace(tmp, folder)
        _prune(root)
        log.info("derived matching arrays written to %s", folder)
        return _load(folder, db, weights, allowed)  # reopened memory-mapped: pages on demand
    except OSError as exc:  # a read-only artifacts folder (a container's volume): keep them in memory
        log.info("matching arrays kept in memory (%s is not writable: %s)", root, exc)
        return computed
