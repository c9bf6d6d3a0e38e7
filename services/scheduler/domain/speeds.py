"""How fast each gait moves, for timing locomotion: the motion database's measured table
(`PlanRequest.gait_speeds`, motiondb.gait_speeds), else the vocabulary's constants.

A (content, style) lookup falls back to the content over all styles, then to
`BASE_SPEED_MPS x STYLE_SPEED_FACTOR` (with one plan warning per content the table lacks).
Durations add the time the clips take to get up to speed when the character starts from
standing (`travel_time_s`). A stated duration picks the forward gait (walk, run, dash) whose
clips cover the speed it needs (`SpeedTable.fit`), with a warning when no clip can.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from proto.v1.plan import GaitSpeed
from services.scheduler.domain.vocabulary import (
    BASE_SPEED_MPS,
    GAIT_OF,
    STEP_LENGTH_M,
    STYLE_SPEED_FACTOR,
    canonical_style,
)

FORWARD_GAITS: tuple[str, ...] = ("walk", "run", "dash")  # one can stand in for another
# Plausible speeds per gait, metres/second, when no table is given: a stated speed outside them
# is named in a warning.
CONSTANT_RANGE_MPS: dict[str, tuple[float, float]] = {
    "walk": (0.3, 2.5), "run": (1.2, 6.0), "dash": (2.5, 9.0),
}
_NOUN = {"walk": "walk", "run": "run", "dash": "dash", "walk-back": "backward walk",
         "walk-left": "sidestep to the left", "walk-right": "sidestep to the right",
         "walk-turn-left": "turning walk", "walk-turn-right": "turning walk"}


@dataclass(frozen=True)
class Gait:
    """Speeds of one content in one style."""

    steady_mps: float  # cruising ground speed, m/s
    accel_s: float  # from standing to 90 % of steady, seconds
    accel_m: float  # ground distance covered meanwhile, metres
    min_mps: float  # slowest clip of the content (all styles), m/s
    max_mps: float  # fastest clip of the content (all styles), m/s


def travel_time_s(length_m: float, gait: Gait, from_rest: bool, factor: float = 1.0) -> float:
    """Seconds to cover `length_m` metres: at the steady speed (x `factor`, the story's
    "slowly"/"quickly"), plus the clips' run-up when starting from standing. A path shorter
    than the run-up is covered as under constant acceleration (distance ~ time squared)."""
    speed = gait.steady_mps * factor
    cruise = length_m / speed
    if not from_rest or gait.accel_s <= 0 or gait.accel_m <= 0:
        return cruise
    run_up_m = gait.accel_m * factor
    if length_m >= run_up_m:
        t = gait.accel_s + (length_m - run_up_m) / speed
    else:
        t = gait.accel_s * math.sqrt(length_m / run_up_m)
    return max(t, cruise)  # a noisy table never makes starting from rest faster


class SpeedTable:
    """Lookups into one plan request's gait speeds (rows as GaitSpeed or their dicts)."""

    def __init__(self, rows: Iterable[GaitSpeed | dict] | None = None) -> None:
        self.measured = rows is not None
        self._rows: dict[tuple[str, str | None], GaitSpeed] = {}
        for row in rows or ():
            r = row if isinstance(row, GaitSpeed) else GaitSpeed.model_validate(row)
            # the database keeps dataset-2's spellings (elderly, exhausted): fold them as the
            # stories' styles are folded; where two fold together, the better-measured wins
            style = None if r.style is None else (canonical_style(r.style) or r.style)
            key = (r.content, style)
            if key not in self._rows or r.clips > self._rows[key].clips:
                self._rows[key] = r
        self.warnings: list[str] = []
        self._warned: set[str] = set()

    def gait(self, content: str, style: str | None) -> Gait:
        """The speeds of `content` in `style` (None = normal)."""
        whole = self._rows.get((content, None))
        row = self._rows.get((content, style or "normal")) or whole
        if row is None or whole is None:
            return self._constant(content, style)
        return Gait(row.steady_mps, row.accel_s, row.accel_m, whole.min_mps, whole.max_mps)

    def step_m(self, content: str, style: str | None) -> float:
        """Step length of `content` in `style`, metres: measured (the style's row, else the
        content's), else the vocabulary's typical value."""
        for key in ((content, style or "normal"), (content, None)):
            row = self._rows.get(key)
            if row is not None and row.step_m is not None:
                return row.step_m
        return STEP_LENGTH_M.get(content, STEP_LENGTH_M["walk"])

    def _constant(self, content: str, style: str | None) -> Gait:
        base = BASE_SPEED_MPS[content]
        if self.measured and content not in self._warned:
            self._warned.add(content)
            self.warnings.append(
                f"The motion database measured no '{content}' clip; its speed is the built-in "
                f"{base:g} m/s.")
        lo, hi = CONSTANT_RANGE_MPS[GAIT_OF[content]]
        return Gait(base * STYLE_SPEED_FACTOR.get(style or "", 1.0), 0.0, 0.0, lo, hi)

    def fit(self, content: str, needed_mps: float) -> tuple[str, str | None]:
        """The content to move at `needed_mps` (a stated duration), and a note when the story's
        own content cannot: a forward gait gives way to the walk, run or dash whose clips span
        that speed (closest steady speed first); beyond every clip, the fastest or slowest
        gait is kept and the note says how far the data goes."""
        own = self.gait(content, None)
        if own.min_mps <= needed_mps <= own.max_mps:
            return content, None
        if content not in FORWARD_GAITS:
            return content, (f"the {_NOUN[content]}s in the data move at "
                             f"{own.min_mps:.1f}-{own.max_mps:.1f} m/s")
        gaits = {g: self.gait(g, None) for g in FORWARD_GAITS}
        covering = [g for g, s in gaits.items() if s.min_mps <= needed_mps <= s.max_mps]
        if covering:
            best = min(covering, key=lambda g: abs(math.log(needed_mps / gaits[g].steady_mps)))
            verb = {"walk": "walks", "run": "runs", "dash": "dashes"}[best]
            return best, (f"faster than any {content} in the data (up to {own.max_mps:.1f} m/s), "
                          f"so it {verb}" if needed_mps > own.max_mps else
                          f"slower than any {content} in the data (from {own.min_mps:.1f} m/s), "
                          f"so it {verb}")
        fastest = max(FORWARD_GAITS, key=lambda g: gaits[g].max_mps)
        slowest = min(FORWARD_GAITS, key=lambda g: gaits[g].min_mps)
        if needed_mps > gaits[fastest].max_mps:
            return fastest, f"the fastest {fastest} in the data is {gaits[fastest].max_mps:.1f} m/s"
        if needed_mps < gaits[slowest].min_mps:
            return slowest, f"the slowest {slowest} in the data is {gaits[slowest].min_mps:.1f} m/s"
        # between two gaits' ranges (tables with gaps): the nearest steady speed
        best = min(FORWARD_GAITS, key=lambda g: abs(math.log(needed_mps / gaits[g].steady_mps)))
        return best, f"no clip in the data moves at that speed; the nearest is a {best}"
