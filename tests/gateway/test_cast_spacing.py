"""The frame-level checks between characters and the wait that resolves a close pass (pure)."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.pipeline.cast_spacing import busy_clips, clip_overlaps, close_runs, hip_distances, padded, with_wait
from motioncore import CANONICAL_FPS
from proto.v1.common import ClipRef
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import Pick
from services.retrieval.domain.busy_clips import BusyClips, BusyClipsBySegment


def _plan(*segments: Segment) -> Plan:
    return Plan(scene="open-floor", duration_s=segments[-1].end_s, backend="rules", start_position=[0.0, 0.0],
                start_facing=0.0, segments=list(segments))


def _walk(index: int, start: float, end: float, source: str | None = None) -> Segment:
    n = round((end - start) * CANONICAL_FPS) + 1
    path = [[0.0, 0.02 * k] for k in range(n)]
    return Segment(index=index, text="walk", kind="locomotion", action="walk", gait="walk", start_s=start,
                   end_s=end, path=path, facing=[0.0] * n, speed_mps=0.6, duration_source="path", source=source,
                   story_span=None if source is None else [0, len(source)])


def _wave(index: int, start: float, end: float, source: str | None = None) -> Segment:
    return Segment(index=index, text="wave", kind="action", action="wave-right-hand", start_s=start, end_s=end,
                   path=[[0.0, 2.0]], facing=[90.0], duration_source="default", source=source,
                   story_span=None if source is None else [0, len(source)])


def _pick(segment: int, clip: int, start: int, n: int, hold: str | None = None) -> Pick:
    ref = ClipRef(db_version="x", clip_id=clip, start=0, stop=1 if hold else n, rotation_deg=0.0,
                  translation_m=(0.0, 0.0), hold_frames=n if hold else None)
    return Pick(segment_index=segment, clip=ref, output_start_frame=start, caption="c", similarity=1.0,
                feature_cost=0.0, hold=hold)


def test_close_runs_are_inclusive_and_ordered() -> None:
    d = np.array([1.0, 0.4, 0.3, 0.9, 0.49, 0.5, 0.1])
    assert close_runs(d, 0.5) == [(1, 2), (4, 4), (6, 6)]
    assert close_runs(np.ones(5), 0.5) == []


def test_a_character_that_ended_stands_at_its_last_frame() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[3.0, 0.0], [2.0, 0.0], [1.2, 0.0], [1.0, 0.3]])
    assert padded(a, 4).tolist() == [[0, 0], [1, 0], [1, 0], [1, 0]]
    assert hip_distances(a, b) == pytest.approx([3.0, 1.0, 0.2, 0.3])
    with pytest.raises(ValueError):
        padded(np.zeros((0, 2)), 3)


def test_a_wait_stands_where_the_segment_begins_and_shifts_the_rest() -> None:
    plan = _plan(_wave(0, 0.0, 2.0), _walk(1, 2.0, 5.0), _wave(2, 5.0, 7.0))
    waited = with_wait(plan, 1, 45, "Ben waits")
    assert [s.index for s in waited.segments] == [0, 1, 2, 3]
    wait = waited.segments[1]
    assert wait.kind == "action" and wait.action == "stand" and wait.path == [plan.segments[1].path[0]]
    assert (wait.start_s, wait.end_s) == (2.0, 3.5) and wait.source == "Ben waits"
    assert waited.segments[2].path == plan.segments[1].path  # the walk itself is unchanged, later
    assert (waited.segments[2].start_s, waited.segments[3].end_s) == (3.5, 8.5)
    assert waited.duration_s == 8.5 and "Ben waits" in waited.warnings
    assert plan.segments[1].start_s == 2.0  # the input is not changed
    with pytest.raises(ValueError):
        with_wait(plan, 3, 10, "x")
    with pytest.raises(ValueError):
        with_wait(plan, 0, 0, "x")


def _fill(index: int, start: float, end: float) -> Segment:
    return Segment(index=index, text="stand", kind="action", action="stand", start_s=start, end_s=end,
                   path=[[0.0, 2.0]], facing=[0.0], duration_source="fill")


def test_a_wait_in_a_plan_on_the_clock_comes_out_of_the_next_fill_that_can_take_it() -> None:
    plan = _plan(_wave(0, 0.0, 2.0), _walk(1, 2.0, 5.0), _fill(2, 5.0, 5.1), _walk(3, 5.1, 7.0), _fill(4, 7.0, 10.0),
                 _wave(5, 10.0, 12.0)).model_copy(update={"fills_on_clock": True})
    waited = with_wait(plan, 1, 45, "Ben waits")  # 1.5 s: the 0.1 s fill cannot take it, the 3 s one can
    assert [(s.start_s, s.end_s) for s in waited.segments] == [
        (0.0, 2.0), (2.0, 3.5), (3.5, 6.5), (6.5, 6.6), (6.6, 8.5), (8.5, 10.0), (10.0, 12.0)]
    assert waited.duration_s == 12.0
    off = with_wait(plan.model_copy(update={"fills_on_clock": False}), 1, 45, "Ben waits")
    assert off.segments[-1].end_s == 13.5 and off.duration_s == 13.5  # off the clock: all of it later
    long = with_wait(plan, 1, 100, "Ben waits")  # 3.3 s: no fill keeps its 0.2 s after it
    assert long.duration_s == pytest.approx(15.333333333)


def test_same_clip_at_the_same_time_is_an_overlap_unless_one_clause_says_both() -> None:
    a = _plan(_walk(0, 0.0, 4.0, "Anna walks"), _wave(1, 4.0, 6.0, "Anna and Ben wave"))
    b = _plan(_walk(0, 0.0, 4.0, "Ben walks"), _wave(1, 4.0, 6.0, "Anna and Ben wave"))
    picks_a = [_pick(0, 7, 0, 60), _pick(0, 8, 60, 60), _pick(1, 9, 120, 60)]
    picks_b = [_pick(0, 8, 30, 60), _pick(0, 7, 90, 30), _pick(1, 9, 120, 60)]
    overlaps = clip_overlaps(picks_a, a, picks_b, b)
    # clip 8 over frames 60-90; clip 7 is played by both but not at once; clip 9 is the shared clause's
    assert [(o.clip_id, o.first, o.stop) for o in overlaps] == [(8, 60, 90)]
    busy = busy_clips([(picks_a, a)], b)
    # the shared clause's clip is busy for Ben's other segments only (his walk), not for his wave
    assert {(x.clip_id, x.start_frame, x.stop_frame, x.start_segment, x.stop_segment) for x in busy} == {
        (7, 0, 60, 0, None), (8, 60, 120, 0, None), (9, 120, 180, 0, 1)}


def test_held_standing_poses_are_not_clips_played_at_once() -> None:
    a = _plan(_wave(0, 0.0, 2.0))
    hold = [_pick(0, 3, 0, 60, hold="standing pose")]
    assert clip_overlaps(hold, a, hold, a) == []
    assert busy_clips([(hold, a)], _plan(_wave(0, 0.0, 2.0, "x"))) == []


def test_busy_clips_mask_only_the_clips_busy_in_the_window() -> None:
    busy = BusyClips([(4, 10, 20), (5, 100, 130), (6, 0, 0)])
    assert busy and not BusyClips()
    assert busy.busy(4, 15, 40) and not busy.busy(4, 20, 40) and not busy.busy(6, 0, 10)
    mask = busy.free_mask(np.array([4, 5, 4, 7]), 0, 12)
    assert mask.tolist() == [False, True, False, True]


def test_busy_clips_by_segment_apply_only_over_their_segments() -> None:
    every = BusyClipsBySegment([(4, 10, 20, 0, None)])
    assert every.at(0).busy(4, 0, 15) and every.at(7).busy(4, 0, 15)
    ranged = BusyClipsBySegment([(4, 10, 20, 0, 2), (5, 0, 50, 2, None)])
    assert ranged.at(1).busy(4, 0, 15) and not ranged.at(1).busy(5, 0, 15)
    assert not ranged.at(2).busy(4, 0, 15) and ranged.at(2).busy(5, 0, 15) and ranged.at(9).busy(5, 0, 15)
    assert ranged and not BusyClipsBySegment() and not BusyClipsBySegment().at(0)
