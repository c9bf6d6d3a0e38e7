"""The upper-body layer of a layered segment ("waves while walking", proto.v1.plan.SegmentLayer):
one action clip matched to the layer's text, looped by the blender over the segment's picks.

The locomotion is picked as for any locomotion segment (segment_walker); the layer only needs
text (its local rotations above the spine are played, not its path), so it is the action clip
whose caption is nearest the layer's text. A layer no clip matches at the text stage's floor
is left out with a warning naming the nearest caption: never a substitute action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from proto.v1.common import ClipRef, LayerClip

if TYPE_CHECKING:
    from services.retrieval.domain.matcher import MotionMatcher


@dataclass(frozen=True)
class LayerChoice:
    """The chosen layer clip of one segment, or why there is none."""

    clip: LayerClip | None
    warnings: list[str]


def choose_layer_clip(matcher: MotionMatcher, text: str, segment_index: int) -> LayerChoice:
    """The action clip for a layer `text` (whole clip, offset 0): the first (lowest id) of the
    clips of the best caption similarity, so that the layer draws nothing from the walk's
    random stream (the locomotion picks are those of the same segment without a layer).
    None with a warning when the best is below the text stage's floor."""
    cands = matcher.candidates(text, "action")
    floor = float(matcher.config.text.min_similarity)
    if cands.text != text or not len(cands.clip_ids) or float(cands.similarities.max()) < floor:
        nearest = ""
        ranked = matcher.text.rank_clips(text, 1, 1)
        if ranked.captions:
            nearest = f"; nearest: {ranked.captions[0]!r} at {float(ranked.similarities[0]):.2f}"
        return LayerChoice(None, [
            f"segment {segment_index}: no action clip matches the upper-body layer {text!r} (floor "
            f"{floor:.2f}{nearest}); the segment is played without it"])
    best = float(cands.similarities.max())
    top = np.flatnonzero(cands.similarities >= best - 1e-6)
    at = int(top[np.argmin(cands.clip_ids[top])])
    clip_id = int(cands.clip_ids[at])
    nframes = int(matcher.clip_stop[clip_id] - matcher.clip_start[clip_id])
    ref = ClipRef(db_version=matcher.db.version, clip_id=clip_id, start=0, stop=nframes)
    return LayerChoice(LayerClip(clip=ref, offset=0, caption=cands.captions[at],
                                 similarity=float(cands.similarities[at])), [])


__all__ = ["LayerChoice", "choose_layer_clip"]
