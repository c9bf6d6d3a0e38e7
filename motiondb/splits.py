"""The train / validation split of whole source files, used by every learned model and eval.

Rule (deterministic, by file, never by frame, so no take leaks across the split):
- dataset-2 clips (bandai-2): held out when the take number (the trailing `_NNN` of the file
  name) is a multiple of 5 -- about 20% of takes of every content and style;
- dataset-1 clips (bandai-1, one take per content and style): held out when the style is
  "proud" or "giant" -- 2 of its 15 styles, every content;
- other sources: held out when the take number is a multiple of 5, else when a stable hash
  of the file name falls in the first fifth.
"""

from __future__ import annotations

import re
import zlib

from motiondb.database import ClipInfo

_TAKE = re.compile(r"_(\d+)\.bvh$", re.IGNORECASE)
DATASET1_VALIDATION_STYLES = frozenset({"proud", "giant"})


def is_validation(clip: ClipInfo) -> bool:
    if clip.dataset == "bandai-1":
        return clip.style in DATASET1_VALIDATION_STYLES
    take = _TAKE.search(clip.name)
    if take:
        return int(take.group(1)) % 5 == 0
    return zlib.crc32(clip.name.encode()) % 5 == 0


def split_clip_ids(clips: list[ClipInfo]) -> tuple[list[int], list[int]]:
    """(train clip ids, validation clip ids)."""
    train: list[int] = []
    validation: list[int] = []
    for clip in clips:
        (validation if is_validation(clip) else train).append(clip.id)
    return train, validation
