"""The story's ties (proto.v1.cast.Interaction) kept on the generated clock.

The plans put each tie on one clock: a meeting's two walks start and end together, a walk to
someone starts when the other has arrived. The generated walks end on arrival, so each
character runs late or early by its own amount; a cast member's standing fills end on the clock
(Plan.fills_on_clock) and take most of it back, and what they cannot take (no fill long enough
before the tie) is left for here: at each tie, in the plans' order, the character that is
ahead of the other stands until the other is where the plan has it, and goes on from there
(gateway.pipeline.cast regenerates its tail). A character early into a standing fill needs no
wait (it stands either way).

Pure functions over plans and picks. Frames are output frames at 30 fps (CANONICAL_FPS), as
Pick.output_start_frame; segment indices are those of the members' plans as planned, mapped to
a character's current plan (with the waits inserted so far) by `TieClock.current`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from gateway.pipeline.cast_spacing import is_fill, with_wait
from motioncore import CANONICAL_FPS
from proto.v1.cast import CastPlan
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick

TIE_TOLERANCE_FRAMES = 15  # 0.5 s: tied segments this far off their planned offset are on time (a wait costs a retake)


@dataclass(frozen=True)
class TiePair:
    """Two segment starts the plans tie together: character `a`'s segment `segment_a` starts
    `offset` frames after character `b`'s segment `segment_b` (negative: before)."""

    a: int
    segment_a: int
    b: int
    segment_b: int
    offset: int
    kind: str  # the Interaction's kind
    frame: int  # the planned start frame of segment_a: the ties are kept in this order


def start_frame(plan: Plan, segment: int) -> int:
    return int(round(plan.segments[segment].start_s * CANONICAL_FPS))


def active_segment(plan: Plan, frame: int) -> int:
    """The segment of `plan` playing at planned frame `frame` (the last one after its end)."""
    for k, s in enumerate(plan.segments):
        if frame < int(round(s.end_s * CANONICAL_FPS)):
            return k
    return len(plan.segments) - 1


def tie_pairs(cast: CastPlan) -> list[TiePair]:
    """The segment starts each interaction ties, in planned order: a meeting's two walks at
    their starts and at their ends (the segments after them), a walk to someone or a follow at
    its start with the segment the other is in then, a wait for someone or an 'after' with the
    segment after the other's. A face ties nothing here: the other stands through it (its fill
    ends on the clock) and the tie after it (the next meeting) holds them together."""
    index = {m.name: i for i, m in enumerate(cast.characters)}
    plans = [m.plan for m in cast.characters]
    pairs: dict[tuple[int, int, int, int], TiePair] = {}

    def add(a: int, sa: int, b: int, sb: int, kind: str) -> None:
        if not (0 <= sa < len(plans[a].segments) and 0 <= sb < len(plans[b].segments)):
            return
        fa, fb = start_frame(plans[a], sa), start_frame(plans[b], sb)
        pairs.setdefault((a, sa, b, sb), TiePair(a, sa, b, sb, fa - fb, kind, fa))

    for tie in cast.interactions:
        a, b = index.get(tie.character), index.get(tie.other)
        if a is None or b is None or a == b:
            continue
        sa, sb = tie.segment, tie.other_segment
        if tie.kind == "meet" and sb is not None:
            add(a, sa, b, sb, tie.kind)
            add(a, sa + 1, b, sb + 1, tie.kind)
        elif tie.kind in ("walk_to", "follow"):
            add(a, sa, b, active_segment(plans[b], start_frame(plans[a], sa)) if sb is None else sb, tie.kind)
        elif tie.kind in ("wait_for", "after") and sb is not None:
            add(a, sa, b, sb + 1, tie.kind)
    return sorted(pairs.values(), key=lambda p: (p.frame, p.a, p.segment_a, p.b, p.segment_b))


def segment_starts(picks: Sequence[Pick]) -> dict[int, int]:
    """The output frame (30 fps) each segment's first pick starts at."""
    out: dict[int, int] = {}
    for p in picks:
        out.setdefault(p.segment_index, p.output_start_frame)
    return out


@dataclass(frozen=True)
class TieWait:
    """Character `character` stands `nframes` (30 fps) before its segment `segment` (its current
    plan's index) so that the tie `pair` starts on its planned offset."""

    character: int
    other: int
    segment: int
    nframes: int
    pair: TiePair


class TieClock:
    """The ties of a cast and the waits inserted for them so far (they shift the segment indices)."""

    def __init__(self, cast: CastPlan, tolerance: int = TIE_TOLERANCE_FRAMES) -> None:
        self.pairs = tie_pairs(cast)
        self.tolerance = tolerance
        self._inserted: list[list[int]] = [[] for _ in cast.characters]  # per character, in insertion order

    def current(self, character: int, segment: int) -> int:
        """The index in the character's current plan of its planned segment `segment`."""
        at = segment
        for k in self._inserted[character]:
            if k <= at:
                at += 1
        return at

    def inserted(self, character: int, segment: int) -> None:
        """A wait was inserted before the character's current segment `segment`."""
        self._inserted[character].append(segment)

    def wait_for(self, pair: TiePair, starts: Sequence[dict[int, int]], plans: Sequence[Plan]) -> TieWait | None:
        """The wait that puts `pair` back on its planned offset, given every character's segment
        starts (`segment_starts` of its picks) and current plan; None when it is on time, when a
        side has not got there, or when the side that is early goes into a standing fill (it
        stands either way)."""
        sa, sb = self.current(pair.a, pair.segment_a), self.current(pair.b, pair.segment_b)
        ga, gb = starts[pair.a].get(sa), starts[pair.b].get(sb)
        if ga is None or gb is None:
            return None
        late = (ga - gb) - pair.offset  # > 0: a is behind its planned offset, so b is early
        if abs(late) <= self.tolerance:
            return None
        who, other, segment = (pair.b, pair.a, sb) if late > 0 else (pair.a, pair.b, sa)
        if is_fill(plans[who].segments[segment]):
            return None
        return TieWait(who, other, segment, abs(late), pair)


def on_clock(plan: Plan) -> Plan:
    """A member's plan as the cast generates it: its standing fills end on the shared clock
    (Plan.fills_on_clock), so the time a walk runs late or early is taken out of the next fill
    and does not carry into the ties after it."""
    return plan if plan.fills_on_clock else plan.model_copy(update={"fills_on_clock": True})


def waited_for(plan: Plan, wait: TieWait, name: str, other: str) -> Plan:
    """`plan` (character `name`'s current one) with its stand for the tie: the other runs that
    late from here on (no fill of its own took it back), so this one does too (else the next
    tie would pull the other way): every later segment moves, none of its fills takes it back."""
    why = (f"{name} stands {wait.nframes / CANONICAL_FPS:.1f} s before segment {wait.segment} "
           f"({plan.segments[wait.segment].text!r}) until {other} is there: the story ties them ({wait.pair.kind})")
    return with_wait(plan, wait.segment, wait.nframes, why, absorbed=False)


def first_tie_fault(clock: TieClock, picks: Sequence[Sequence[Pick]], plans: Sequence[Plan]) -> int | None:
    """The first output frame (30 fps) where a character would stand for a tie, given the picks
    made so far (a streamed cast's first pass: the frames from there on may change)."""
    starts = [segment_starts(p) for p in picks]
    frames = [starts[w.character][w.segment] for w in (clock.wait_for(p, starts, plans) for p in clock.pairs)
              if w is not None]
    return min(frames, default=None)


__all__ = ["TIE_TOLERANCE_FRAMES", "TieClock", "TiePair", "TieWait", "active_segment", "first_tie_fault",
           "on_clock", "segment_starts", "start_frame", "tie_pairs", "waited_for"]
