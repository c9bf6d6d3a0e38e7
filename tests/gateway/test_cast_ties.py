"""The story's ties read from a CastPlan, and the wait that puts one back on its planned offset (pure)."""

from __future__ import annotations

from gateway.pipeline.cast_ties import TIE_TOLERANCE_FRAMES, TieClock, first_tie_fault, segment_starts, tie_pairs
from motioncore import CANONICAL_FPS
from proto.v1.cast import CastMember, CastPlan, Interaction
from proto.v1.common import ClipRef
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import Pick


def _seg(index: int, start: float, end: float, kind: str = "locomotion", source: str = "path") -> Segment:
    walk = kind == "locomotion"
    return Segment(index=index, text="walk" if walk else "stand", kind=kind, action="walk" if walk else "stand",
                   gait="walk" if walk else None, start_s=start, end_s=end,
                   path=[[0.0, 0.0], [0.0, 1.0]] if walk else [[0.0, 0.0]], facing=[0.0, 0.0] if walk else [0.0],
                   duration_source=source)


def _plan(*segments: Segment) -> Plan:
    return Plan(scene="park", duration_s=segments[-1].end_s, backend="rules", start_position=[0.0, 0.0],
                start_facing=0.0, segments=list(segments))


def _cast() -> CastPlan:
    """Anna walks to the fountain (0-8 s) and stands; Ben stands, walks to her (8-15 s), stands;
    then they meet at the gate (both walk 18-33 s)."""
    anna = _plan(_seg(0, 0.0, 8.0), _seg(1, 8.0, 18.0, "action", "fill"), _seg(2, 18.0, 33.0),
                 _seg(3, 33.0, 40.0, "action", "fill"))
    ben = _plan(_seg(0, 0.0, 8.0, "action", "fill"), _seg(1, 8.0, 15.0), _seg(2, 15.0, 18.0, "action", "fill"),
                _seg(3, 18.0, 33.0), _seg(4, 33.0, 40.0))
    return CastPlan(scene="park", duration_s=40.0, backend="rules",
                    characters=[CastMember(name="Anna", plan=anna), CastMember(name="Ben", plan=ben)],
                    interactions=[Interaction(kind="walk_to", character="Ben", other="Anna", segment=1),
                                  Interaction(kind="face", character="Ben", other="Anna", segment=2),
                                  Interaction(kind="meet", character="Anna", other="Ben", segment=2, other_segment=3)])


def _picks(*starts_s: float) -> list[Pick]:
    """One pick per segment, segment k starting at starts_s[k] seconds."""
    ref = ClipRef(db_version="x", clip_id=1, start=0, stop=1, rotation_deg=0.0, translation_m=(0.0, 0.0))
    return [Pick(segment_index=k, clip=ref, output_start_frame=round(s * CANONICAL_FPS), caption="c",
                 similarity=1.0, feature_cost=0.0) for k, s in enumerate(starts_s)]


def test_the_ties_are_a_walk_to_someone_at_its_start_and_a_meeting_at_both_ends() -> None:
    pairs = tie_pairs(_cast())
    got = [(p.kind, p.a, p.segment_a, p.b, p.segment_b, p.offset) for p in pairs]
    # Ben's walk starts as Anna's stand (she has arrived); the meeting's walks start and end together;
    # the bow ties nothing of its own (she stands through it)
    assert got == [("walk_to", 1, 1, 0, 1, 0), ("meet", 0, 2, 1, 3, 0), ("meet", 0, 3, 1, 4, 0)]


def test_the_one_ahead_waits_unless_it_goes_into_a_stand() -> None:
    cast = _cast()
    plans = [m.plan for m in cast.characters]
    clock = TieClock(cast)
    walk_to, meet_start, meet_end = clock.pairs
    on_time = [segment_starts(_picks(0.0, 8.0, 18.0, 33.0)), segment_starts(_picks(0.0, 8.1, 15.1, 18.1, 33.0))]
    assert all(clock.wait_for(p, on_time, plans) is None for p in clock.pairs)  # 3 frames off: on time
    # Ben's walk to Anna ran 2 s late: at the meeting Anna is ahead and stands 2 s before her walk
    late = [segment_starts(_picks(0.0, 8.0, 18.0, 33.0)), segment_starts(_picks(0.0, 8.0, 17.0, 20.0, 35.0))]
    wait = clock.wait_for(meet_start, late, plans)
    assert wait is not None and (wait.character, wait.other, wait.segment, wait.nframes) == (0, 1, 2, 60)
    assert first_tie_fault(clock, [_picks(0.0, 8.0, 18.0, 33.0), _picks(0.0, 8.0, 17.0, 20.0, 35.0)],
                           plans) == 18 * CANONICAL_FPS
    # Anna arrived at the fountain 2 s early: she is ahead, but into her stand (she stands either way)
    early = [segment_starts(_picks(0.0, 6.0, 18.0, 33.0)), segment_starts(_picks(0.0, 8.0, 15.0, 18.0, 33.0))]
    assert clock.wait_for(walk_to, early, plans) is None
    # Anna arrived 2 s late: Ben is ahead and stands before his walk to her
    wait = clock.wait_for(walk_to, [segment_starts(_picks(0.0, 10.0, 18.0, 33.0)), early[1]], plans)
    assert wait is not None and (wait.character, wait.segment, wait.nframes) == (1, 1, 60)
    assert clock.wait_for(meet_end, late, plans) is None  # Ben arrives 2 s late: Anna, ahead, is into her stand
    assert TIE_TOLERANCE_FRAMES < 60


def test_a_wait_inserted_moves_the_later_segments_of_that_character_only() -> None:
    clock = TieClock(_cast())
    clock.inserted(0, 2)  # a wait before Anna's segment 2
    assert [clock.current(0, k) for k in range(4)] == [0, 1, 3, 4]
    clock.inserted(0, 1)  # and one before her segment 1 (indices now with the first inserted)
    assert [clock.current(0, k) for k in range(4)] == [0, 2, 4, 5]
    assert [clock.current(1, k) for k in range(5)] == [0, 1, 2, 3, 4]
