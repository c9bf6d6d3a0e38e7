"""Serving the PMT network with onnxruntime: the checkpoint exported once, then run without torch.

Importing torch is most of a CLI start (3+ s on the 2-core machine, against 0.4 s for
onnxruntime), so the blender runs the network exported to ONNX (`onnx_export`) and keeps the
export in a cache folder, one entry per checkpoint content and iteration count:

    <cache_dir>/<sha256 of the .pt, 24 hex>-r<iterations>-v<EXPORT_FORMAT>/
        network.onnx    the graph: x (B, T, D), nmissing (B,), nvalid (B,) -> state (B, T, D)
        info.json       the checkpoint without its weights (config, skeleton, db_version, meta)

A missing entry is made from the checkpoint (that one start imports torch); a changed
checkpoint has another hash, so an entry is never stale. The exported graph is checked
against the torch model on probe batches before it is kept. Where the cache folder cannot be
written (a read-only install), the export is used from memory, with a warning that every
start will export again.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from services.blender.domain.model_config import PMTConfig

if TYPE_CHECKING:
    from onnxruntime import InferenceSession

log = logging.getLogger("storymotion.blender")

EXPORT_FORMAT = 1  # bump when the exported graph's inputs or outputs change
PARITY_TOLERANCE = 1e-4  # largest |torch - onnxruntime| accepted on the probe batch


class OnnxNetwork:
    """A checkpoint's PMT run by onnxruntime sessions, one per iteration count: the count given
    at load (serving's), and any other (an evaluation's "pmt@rK") exported on its first use."""

    def __init__(self, checkpoint: Path, cfg: PMTConfig, cache_dir: Path, threads: int = 1,
                 graphs: dict[int, Path | bytes] | None = None) -> None:
        self.checkpoint, self.cfg, self.cache_dir, self.threads = Path(checkpoint), cfg, Path(cache_dir), threads
        self._sessions = {r: self._session(graph) for r, graph in (graphs or {}).items()}

    def _session(self, graph: Path | bytes) -> InferenceSession:
        import onnxruntime as ort

        options = ort.SessionOptions()
        # one intra-op thread is the fastest on a shared 2-core machine (BlenderSettings.blender_threads)
        options.intra_op_num_threads = max(0, int(self.threads))
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.log_severity_level = 3
        source = graph if isinstance(graph, bytes) else str(graph)
        return ort.InferenceSession(source, options, providers=["CPUExecutionProvider"])

    def infer(self, x: np.ndarray, nmissing: np.ndarray, nvalid: np.ndarray, iterations: int) -> np.ndarray:
        session = self._sessions.get(iterations)
        if session is None:
            from services.blender.domain.checkpoint import CheckpointError, info_config

            graph, info = exported_checkpoint(self.checkpoint, iterations, self.cache_dir)
            if info_config(self.checkpoint, info) != self.cfg:
                raise CheckpointError(f"{self.checkpoint} holds another model than the one loaded; restart to load it")
            session = self._sessions[iterations] = self._session(graph)
        feed = {
            "x": np.ascontiguousarray(x, dtype=np.float32),
            "nmissing": np.asarray(nmissing, dtype=np.int64),
            "nvalid": np.asarray(nvalid, dtype=np.int64),
        }
        return session.run(None, feed)[0]


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def cache_entry(checkpoint: Path, iterations: int, cache_dir: Path) -> Path:
    """The cache folder of one checkpoint's export for `iterations` iterations."""
    return Path(cache_dir) / f"{file_digest(checkpoint)[:24]}-r{iterations}-v{EXPORT_FORMAT}"


def exported_checkpoint(checkpoint: Path, iterations: int, cache_dir: Path) -> tuple[Path | bytes, dict]:
    """(network.onnx, or the graph's bytes where the cache cannot be written; the checkpoint's
    info) of a checkpoint, exporting it first when the cache has no entry for it. Raises
    CheckpointError as `load_checkpoint` does when the file is missing or unreadable."""
    from services.blender.domain.checkpoint import existing_checkpoint

    checkpoint = existing_checkpoint(checkpoint)
    entry = cache_entry(checkpoint, iterations, cache_dir)
    onnx_path, info_path = entry / "network.onnx", entry / "info.json"
    if onnx_path.exists() and info_path.exists():
        try:
            return onnx_path, json.loads(info_path.read_text())
        except (OSError, ValueError):
            log.warning("unreadable ONNX cache entry %s; exporting again", entry)
    graph, info = _export(checkpoint, iterations)
    try:
        _store(entry, graph, info)
    except OSError as exc:
        log.warning("cannot keep the ONNX export of %s in %s (%s): using it from memory; every start will "
                    "export it again (set STORYMOTION_BLENDER_ONNX_CACHE_DIR to a writable folder)",
                    checkpoint.name, cache_dir, exc)
        return graph, info
    return onnx_path, info


def _export(checkpoint: Path, iterations: int) -> tuple[bytes, dict]:
    """(ONNX bytes checked against the torch model, the checkpoint's info as info.json keeps it)."""
    from services.blender.domain.checkpoint import load_checkpoint
    from services.blender.domain.onnx_export import check_parity, export_network

    log.info("exporting %s to ONNX for %d iterations (once per checkpoint) ...", checkpoint.name, iterations)
    model, info = load_checkpoint(checkpoint)
    graph = export_network(model, iterations)
    check_parity(model, graph, iterations, PARITY_TOLERANCE)
    return graph, json.loads(json.dumps(info))  # the same types as a later start reads from the cache


def _store(entry: Path, graph: bytes, info: dict) -> None:
    """Write a cache entry atomically: a reader sees the whole folder or none."""
    entry.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{entry.name}.", dir=entry.parent))
    try:
        (staging / "network.onnx").write_bytes(graph)
        (staging / "info.json").write_text(json.dumps(info))
        if entry.exists():  # an unreadable entry, or another process's export that just landed
            shutil.rmtree(entry, ignore_errors=True)
        os.replace(staging, entry)
    except OSError:
        if not (entry / "network.onnx").exists():
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)


__all__ = ["EXPORT_FORMAT", "OnnxNetwork", "cache_entry", "exported_checkpoint", "file_digest"]
