"""Regenerating one character of a cast from a segment on, not from its start.

Each character's run records the stages' checkpoints at its segment boundaries
(gateway.pipeline.resume's Recorder) into a store of its own, not the edit cache: a cast
character's content hash does not cover the clips the others play. When the cast's checks
regenerate it from segment k (a wait inserted before k, or segment k's clips matched again
with the others' excluded), the stages go on from the checkpoint at k, as an edit does: only
the tail is made. The frames before the restart frame and the picks of the segments before k
are the run's own; the tail's retrieval walk starts from the state the first run had at k, with
the others' clips excluded from there on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from gateway.pipeline.resume import ResultCheckpoints, ResumeFrom
from proto.v1.frames import FrameChunk
from proto.v1.retrieval import BusyClip, Pick


class CharacterCheckpoints:
    """Where one character's generation records its checkpoints (a Recorder's cache: `put`)."""

    def __init__(self) -> None:
        self.entry: ResultCheckpoints | None = None

    def put(self, entry: ResultCheckpoints) -> None:
        self.entry = entry


@dataclass(frozen=True)
class Retake:
    """A character generated again from `segment` on: the checkpoint it goes on from and where
    the new checkpoints go."""

    segment: int  # the first segment of the plan that changes (or is matched again)
    resume: ResumeFrom
    store: CharacterCheckpoints

    @property
    def from_frame(self) -> int:
        """The first output frame the retake makes (earlier ones are the previous run's)."""
        return self.resume.from_frame


def retake_from(store: CharacterCheckpoints | None, segment: int, transition_frames: int, fps: float) -> Retake | None:
    """The retake at `segment` of the run that recorded into `store`, or None (nothing recorded,
    or no checkpoint exactly at the segment: one before it would redo segments whose picks the
    new exclusions may change, so the prefix would no longer be the run's own)."""
    entry = None if store is None else store.entry
    if entry is None or segment <= 0:
        return None
    from_frame = entry.restart_frame(segment, transition_frames, fps)
    checkpoint = entry.resume_point(segment, from_frame)
    if checkpoint is None or checkpoint.segment != segment:
        return None
    return Retake(segment, ResumeFrom(entry, checkpoint, from_frame), CharacterCheckpoints())


def exclusions_from(previous: list[BusyClip], busy: list[BusyClip], segment: int) -> list[BusyClip]:
    """What a character matched again from `segment` avoids: before it, what its previous run
    avoided there (`previous`, that run's exclusions); from it on, `busy`. A walk from the start
    with these makes the previous run's picks before `segment` and a retake's from it on, so a
    pipeline that cannot resume gives the same character as one that retakes its tail."""
    head = [b.model_copy(update={"stop_segment": segment if b.stop_segment is None else min(b.stop_segment, segment)})
            for b in previous if b.start_segment < segment]
    # a busy clip limited to some segments (another's pick of a clause this one shares) keeps its limits
    tail = [b.model_copy(update={"start_segment": max(b.start_segment, segment)}) for b in busy
            if b.stop_segment is None or b.stop_segment > max(b.start_segment, segment)]
    return [*head, *tail]


def head_of(chunk: FrameChunk, stop: int) -> FrameChunk:
    """The frames of `chunk` before frame index `stop` (none when it starts there or later)."""
    keep = min(max(stop - chunk.start_frame, 0), chunk.nframes)
    if keep == chunk.nframes:
        return chunk
    synthesized = None if chunk.synthesized is None else chunk.synthesized[:keep]
    return replace(chunk, root_positions=chunk.root_positions[:keep], rotations=chunk.rotations[:keep],
                   segment_ids=chunk.segment_ids[:keep], synthesized=synthesized)


def spliced(retake: Retake, picks: list[Pick], chunks: list[FrameChunk], tail_picks: list[Pick],
            tail_chunks: list[FrameChunk]) -> tuple[list[Pick], list[FrameChunk]]:
    """The whole run: the previous run's picks of the segments before the retake's and its frames
    before the retake's first frame, then the retake's picks and frames."""
    head_picks = [p for p in picks if p.segment_index < retake.segment]
    head = [h for h in (head_of(c, retake.from_frame) for c in chunks) if h.nframes]
    if tail_chunks and tail_chunks[0].start_frame != retake.from_frame:
        raise RuntimeError(f"the retake's frames start at {tail_chunks[0].start_frame}, not {retake.from_frame}")
    return [*head_picks, *tail_picks], [*head, *tail_chunks]


__all__ = ["CharacterCheckpoints", "Retake", "exclusions_from", "head_of", "retake_from", "spliced"]
