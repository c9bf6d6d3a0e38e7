"""The parsers' common output: a list of Steps (what happens, where, how long), before timing
and path planning turn them into plan segments."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

StepKind = Literal["locomotion", "action", "wander", "shift", "relative", "turn", "stand", "circle"]


@dataclass
class Step:
    """One thing the character does.

    kind: 'locomotion' = go to `location` (or back / to the start); 'action' = a gesture
    where the character stands (after walking to `location` if that is elsewhere);
    'wander' = walk about and return (idle time, "walks around", "waits");
    'shift' = a short relative move (sidestep, step back) of `shift_m` metres;
    'relative' = a move relative to the character (motion_language.py): `direction_deg` from
    its facing (+ = left), `distance_m` metres or `steps` steps, at `speed_mps` if stated;
    'turn' = turn by `turn_deg` (+ = left), on the spot when `in_place`;
    'stand' = stand still (no travel), `turn_deg` turned on the spot meanwhile;
    'circle' = walk a circle, `turn_deg` 360 (left, counter-clockwise) or -360 (clockwise).
    """

    kind: StepKind
    action: str  # vocabulary content name, e.g. 'walk', 'wave-right-hand'
    style: str | None = None  # canonical style name or None
    location: str | None = None  # canonical scene location name
    duration_s: float | None = None  # stated duration, seconds (None: from path or default)
    speed_factor: float = 1.0  # manner ("slowly", "quickly") multiplier on the gait speed
    back: bool = False  # "goes back" without a destination: to the previous place
    to_start: bool = False  # "goes home" / "back to where she started"
    fill: bool = False  # idle time ("waits") filled with walking
    shift_m: float = 0.0  # for kind 'shift'
    repeats: int = 1  # "twice", "three times": the default duration is multiplied
    source: str = ""  # the story clause
    text: str | None = None  # an open action's phrase, then its caption (open_vocabulary.py); None: from action
    warnings: list[str] = field(default_factory=list)
    direction_deg: float = 0.0  # 'relative': direction of travel from the facing, degrees, + = left
    distance_m: float | None = None  # 'relative': metres (None: from `steps`, the duration or default)
    steps: float | None = None  # 'relative': a distance in steps of this gait (step length measured)
    speed_mps: float | None = None  # stated speed, m/s (None: the gait's, x speed_factor)
    as_previous: bool = False  # 'relative' with no length stated: as long as the move before ("backward, then forward")
    turn_deg: float = 0.0  # 'turn' / 'stand' / 'circle': heading change, degrees, + = left
    in_place: bool = False  # 'turn': on the spot
    span: tuple[int, int] | None = None  # characters [start, end) of the story it came from
    layer: Step | None = None  # movement kinds: an 'action' performed at the same time by the upper body
