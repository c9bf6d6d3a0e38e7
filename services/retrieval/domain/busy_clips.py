"""Clips other characters play, and when: a story with several characters does not show two
people playing the same captured take at the same moment (proto.v1.retrieval.BusyClip).

The walker asks, for each pick, which of the searched frames belong to a clip that is busy
over the output frames the pick would play; those frames leave the search unless nothing
else is left (then the pick keeps its clip and says so).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


class BusyClips:
    """clip id -> output frame intervals [start, stop) (30 fps) where another character plays it."""

    def __init__(self, busy: Iterable[tuple[int, int, int]] = ()) -> None:
        spans: dict[int, list[tuple[int, int]]] = {}
        for clip_id, start, stop in busy:
            if stop > start:
                spans.setdefault(int(clip_id), []).append((int(start), int(stop)))
        self._spans = {k: np.asarray(sorted(v), dtype=np.int64).reshape(-1, 2) for k, v in spans.items()}

    def __bool__(self) -> bool:
        return bool(self._spans)

    def busy(self, clip_id: int, start: int, stop: int) -> bool:
        """Whether `clip_id` is played by another character anywhere in output frames [start, stop)."""
        spans = self._spans.get(int(clip_id))
        if spans is None or stop <= start:
            return False
        return bool(np.any((spans[:, 0] < stop) & (spans[:, 1] > start)))

    def free_mask(self, clip_ids: np.ndarray, start: int, stop: int) -> np.ndarray:
        """(K,) bool: which of clip_ids (K,) nobody else plays in output frames [start, stop)."""
        clip_ids = np.asarray(clip_ids, dtype=np.int64)
        out = np.ones(len(clip_ids), dtype=bool)
        if not self._spans:
            return out
        for cid in np.unique(clip_ids):
            if self.busy(int(cid), start, stop):
                out[clip_ids == cid] = False
        return out


class BusyClipsBySegment:
    """The BusyClips each plan segment's picks avoid: an entry (clip id, start frame, stop frame,
    first segment, one past the last segment or None) applies to the picks of its segments only."""

    def __init__(self, busy: Iterable[tuple[int, int, int, int, int | None]] = ()) -> None:
        self._entries = [(int(c), int(a), int(b), int(s), None if t is None else int(t)) for c, a, b, s, t in busy]
        self._ranged = any(s != 0 or t is not None for *_, s, t in self._entries)
        self._every = None if self._ranged else BusyClips(e[:3] for e in self._entries)
        self._by_segment: dict[int, BusyClips] = {}

    def __bool__(self) -> bool:
        return bool(self._entries)

    def at(self, segment: int) -> BusyClips:
        """The clips segment `segment`'s picks avoid, and when."""
        if self._every is not None:
            return self._every
        if segment not in self._by_segment:
            self._by_segment[segment] = BusyClips(
                (c, a, b) for c, a, b, s, t in self._entries if s <= segment and (t is None or segment < t))
        return self._by_segment[segment]


__all__ = ["BusyClips", "BusyClipsBySegment"]
