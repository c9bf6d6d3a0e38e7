"""A plan whose fills end on the clock (Plan.fills_on_clock, a cast member's): the standing fill
after a walk that arrives late or early ends at its planned end frame, so what follows starts on
the plan's clock; without the flag the fill plays its planned length, as a one-character plan does."""

from __future__ import annotations

from motioncore import CANONICAL_FPS
from proto.v1.plan import Plan, Segment
from services.retrieval.domain.segment_walker import FILL_MIN_FRAMES


def _plan(walk_s: float, fill_s: float, *, on_clock: bool) -> Plan:
    """A 4 m walk planned to take `walk_s`, a standing fill of `fill_s`, a 2 s wave."""
    n = round(walk_s * CANONICAL_FPS) + 1
    path = [[0.0, 4.0 * k / (n - 1)] for k in range(n)]
    walk = Segment(index=0, text="walk", kind="locomotion", action="walk", gait="walk", start_s=0.0, end_s=walk_s,
                   path=path, facing=[0.0] * n, location="bench", duration_source="path")
    end = walk_s + fill_s
    fill = Segment(index=1, text="stand", kind="action", action="stand", start_s=walk_s, end_s=end,
                   path=[path[-1]], facing=[0.0], duration_source="fill")
    wave = Segment(index=2, text="wave", kind="action", action="wave-right-hand", start_s=end, end_s=end + 2.0,
                   path=[path[-1]], facing=[0.0], duration_source="default")
    return Plan(scene="test", duration_s=end + 2.0, backend="rules", start_position=[0.0, 0.0], start_facing=0.0,
                segments=[walk, fill, wave], fills_on_clock=on_clock)


def _starts(matcher, plan: Plan) -> dict[int, int]:
    out: dict[int, int] = {}
    for p in matcher.match_plan(plan, seed=2):
        out.setdefault(p.segment_index, p.output_start_frame)
    return out


def test_a_fill_on_the_clock_ends_at_its_planned_end_whenever_the_walk_arrived(matcher) -> None:
    planned = round(7.0 * CANONICAL_FPS)  # the wave's planned first frame
    alone = _starts(matcher, _plan(2.0, 5.0, on_clock=False))
    arrived = alone[1]
    assert arrived != round(2.0 * CANONICAL_FPS)  # the walk did not arrive on its planned frame
    assert alone[2] == arrived + 5 * CANONICAL_FPS != planned  # off the clock: the fill's length, from the arrival
    on = _starts(matcher, _plan(2.0, 5.0, on_clock=True))
    assert on[1] == arrived and on[2] == planned  # the same walk; the wave on the plan's clock
    assert "fills_on_clock" not in _plan(2.0, 5.0, on_clock=False).model_dump(mode="json")  # one plan's JSON as before


def test_a_fill_after_a_walk_later_than_it_is_long_still_plays_a_few_frames(matcher) -> None:
    late = _starts(matcher, _plan(0.5, 0.2, on_clock=True))  # 4 m in 0.5 s: it arrives seconds late
    assert late[1] > round(0.7 * CANONICAL_FPS)
    assert late[2] - late[1] == FILL_MIN_FRAMES
