"""The text stage's result for one (text, kind): the candidate clips a segment's picks are
searched among (matcher.MotionMatcher.candidates makes it; segment_walker reads it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Candidates:
    """The text stage's result for one (text, kind)."""

    text: str  # the text actually matched (the fallback when the segment's text matched nothing)
    clip_ids: np.ndarray  # (K,) int64, after outlier removal
    similarities: np.ndarray  # (K,)
    captions: list[str]
    rejected_outliers: int
    warnings: list[str] = field(default_factory=list)
    tier: np.ndarray | None = None  # (K',) the semantic tier's clip ids (subset); None = the whole set

    def lookup(self, clip_id: int) -> tuple[float, str]:
        """(similarity, caption) of one candidate clip."""
        at = int(np.flatnonzero(self.clip_ids == clip_id)[0])
        return float(self.similarities[at]), self.captions[at]


__all__ = ["Candidates"]
