"""Splicing a cast character's retake onto the run before it (gateway.pipeline.cast_resume)."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.pipeline.cast_resume import CharacterCheckpoints, Retake, exclusions_from, head_of, retake_from, spliced
from gateway.pipeline.resume import Checkpoint, ResultCheckpoints, ResumeFrom
from proto.v1.frames import FrameChunk
from proto.v1.plan import Plan
from proto.v1.retrieval import BusyClip, ClipRef, Pick


def _chunk(start: int, n: int, value: float) -> FrameChunk:
    return FrameChunk(start_frame=start, fps=30.0, root_positions=np.full((n, 3), value, np.float32),
                      rotations=np.zeros((n, 2, 4), np.float32), segment_ids=np.full(n, int(value), np.int32),
                      synthesized=np.zeros(n, bool))


def _pick(segment: int, start: int, n: int) -> Pick:
    clip = ClipRef(db_version="v", clip_id=segment, start=0, stop=n, rotation_deg=0.0, translation_m=(0.0, 0.0))
    return Pick(segment_index=segment, clip=clip, output_start_frame=start, caption="c", similarity=1.0,
                feature_cost=0.0)


def test_head_of_keeps_the_frames_before_the_stop() -> None:
    c = _chunk(10, 8, 1.0)
    assert head_of(c, 20) is c
    assert head_of(c, 13).nframes == 3 and head_of(c, 13).synthesized.shape == (3,)
    assert head_of(c, 5).nframes == 0


def _retake(segment: int, from_frame: int) -> Retake:
    cp = Checkpoint(segment=segment, walk=None, blend=None, assembler=None, metrics=None, pending=(), npicks=0,
                    synthesized=0, recent=())
    entry = ResultCheckpoints("h", Plan.model_construct(segments=[]), [], {segment: cp})
    return Retake(segment, ResumeFrom(entry, cp, from_frame), CharacterCheckpoints())


def test_spliced_is_the_previous_prefix_then_the_retake() -> None:
    picks = [_pick(0, 0, 30), _pick(1, 30, 30), _pick(2, 60, 30)]
    chunks = [_chunk(0, 40, 0.0), _chunk(40, 50, 1.0)]
    retake = _retake(1, 25)
    tail_picks = [_pick(1, 30, 40), _pick(2, 70, 20)]
    tail = [_chunk(25, 65, 5.0)]
    out_picks, out_chunks = spliced(retake, picks, chunks, tail_picks, tail)
    assert [p.segment_index for p in out_picks] == [0, 1, 2] and out_picks[1] is tail_picks[0]
    assert [(c.start_frame, c.nframes) for c in out_chunks] == [(0, 25), (25, 65)]
    with pytest.raises(RuntimeError, match="start at 30"):
        spliced(retake, picks, chunks, tail_picks, [_chunk(30, 60, 5.0)])


def test_no_retake_without_a_checkpoint_at_the_segment() -> None:
    store = CharacterCheckpoints()
    assert retake_from(None, 1, 10, 30.0) is None and retake_from(store, 1, 10, 30.0) is None
    store.put(_retake(2, 0).resume.entry)
    assert retake_from(store, 0, 10, 30.0) is None  # from the start: the whole character again
    assert retake_from(store, 1, 10, 30.0) is None  # the checkpoint is at segment 2, not 1


def test_a_regeneration_avoids_the_previous_exclusions_before_its_segment_and_the_new_from_it() -> None:
    def busy(clip: int, **segments) -> BusyClip:
        return BusyClip(clip_id=clip, start_frame=0, stop_frame=30, **segments)

    previous = [busy(1, stop_segment=2), busy(2, start_segment=2), busy(3, start_segment=4)]
    got = exclusions_from(previous, [busy(7), busy(8)], 3)
    assert [(b.clip_id, b.start_segment, b.stop_segment) for b in got] == [
        (1, 0, 2), (2, 2, 3), (7, 3, None), (8, 3, None)]
    assert [(b.clip_id, b.start_segment, b.stop_segment) for b in exclusions_from([], [busy(7)], 1)] == [(7, 1, None)]
    # a clip busy for some segments only keeps those limits from the retake's segment on
    limited = [busy(5, stop_segment=2), busy(6, start_segment=4, stop_segment=6), busy(9, start_segment=1)]
    assert [(b.clip_id, b.start_segment, b.stop_segment) for b in exclusions_from([], limited, 3)] == [
        (6, 4, 6), (9, 3, None)]
