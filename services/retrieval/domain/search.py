"""Feature search restricted to the text candidates: one FAISS IVF index per weight profile.

The inverted lists are the database clips (list c holds the frames of clip c that may start a
pick), so restricting a search to the text stage's candidate clips is `search_preassigned`
over exactly those lists: the cost grows with the candidates' frames, not the database. The
vectors are z-scored features times sqrt(group weight), so FAISS's squared L2 distance is the
weighted cost. `bruteforce_search` is the plain numpy scan of the same cost, kept as the
reference the benchmark and tests compare against.
"""

from __future__ import annotations

import threading
from typing import Any

import faiss
import numpy as np


class FeatureIndex:
    def __init__(self, vectors: np.ndarray, frames: np.ndarray, frame_clip: np.ndarray, nclips: int) -> None:
        """vectors (M, D) float32 weighted features of the indexed frames (M,) (global frame
        ids), frame_clip (N,) clip id per database frame."""
        vectors = np.ascontiguousarray(vectors, dtype=np.float32)
        d = vectors.shape[1]
        self.quantizer = faiss.IndexFlatL2(d)
        self.quantizer.add(np.zeros((nclips, d), dtype=np.float32))  # never searched: lists are preassigned
        self.index = faiss.IndexIVFFlat(self.quantizer, d, nclips, faiss.METRIC_L2)
        self.index.is_trained = True
        # keep our own references: faiss.contrib's add_preassigned rebinds its `ids` argument
        # to a raw pointer, so a temporary ids array can be freed before FAISS copies it
        lists = np.ascontiguousarray(frame_clip[frames], dtype=np.int64)
        ids = np.ascontiguousarray(frames, dtype=np.int64)
        self.index.add_core(len(ids), faiss.swig_ptr(vectors), faiss.swig_ptr(ids), faiss.swig_ptr(lists))
        self._lock = threading.Lock()  # nprobe is index state: one search at a time per index
        self.counts = np.bincount(frame_clip[frames], minlength=nclips)
        self.nvectors = len(frames)

    @classmethod
    def load(cls, path, frames: np.ndarray, frame_clip: np.ndarray, nclips: int) -> FeatureIndex:  # noqa: ANN001
        """An index written by faiss.write_index, memory-mapped (its lists stay on disk, read-only)."""
        self = cls.__new__(cls)
        self.index = faiss.read_index(str(path), faiss.IO_FLAG_MMAP | faiss.IO_FLAG_READ_ONLY)  # type: ignore[assignment]
        if self.index.ntotal != len(frames):
            raise ValueError(f"{path} holds {self.index.ntotal} vectors, expected {len(frames)}")
        self.quantizer = self.index.quantizer  # type: ignore[assignment]
        self._lock = threading.Lock()
        self.counts = np.bincount(frame_clip[frames], minlength=nclips)
        self.nvectors = len(frames)
        return self

    def has_frames(self, clip_ids: np.ndarray) -> np.ndarray:
        return self.counts[clip_ids] > 0

    def search(self, query: np.ndarray, clip_ids: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(costs (k',), frames (k',)) best first among the frames of clip_ids; query (D,)."""
        lists = np.ascontiguousarray(clip_ids, dtype=np.int64)[None, :]
        q = np.ascontiguousarray(query, dtype=np.float32)[None, :]
        # the Python wrapper (faiss/class_wrappers.py) returns (D, I); the stubs describe the C call
        search: Any = self.index.search_preassigned
        with self._lock:
            self.index.nprobe = lists.shape[1]
            costs, frames = search(q, k, lists, None)
        keep = frames[0] >= 0
        return costs[0][keep], frames[0][keep]


def bruteforce_search(
    normalised: np.ndarray, weights: np.ndarray, query_normalised: np.ndarray, allowed: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """The numpy reference: weighted squared distance to every frame (N, D), masked by allowed (N,)."""
    cost = (np.square(normalised - query_normalised[None, :]) * weights[None, :]).sum(axis=1)
    cost = np.where(allowed, cost, np.inf)
    k = min(k, int(allowed.sum()))
    if k == 0:
        return np.empty(0, dtype=np.float32), np.empty(0, dtype=np.int64)
    top = np.argpartition(cost, k - 1)[:k]
    top = top[np.argsort(cost[top], kind="stable")]
    return cost[top].astype(np.float32), top.astype(np.int64)
