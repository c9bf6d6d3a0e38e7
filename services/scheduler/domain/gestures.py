"""Which vocabulary content a verb means, from the words that follow it (the place readers):
gestures ("waves goodbye", "raises both hands", "dances for a long time"), the turns of a walk
("walks and turns left") and sidesteps ("steps to the right")."""

from __future__ import annotations

from collections.abc import Sequence

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg

LONG_DANCE_S = 12.0  # a stated dance at least this long takes the long dance clip


def gesture(lemma: str, after: Sequence[str], duration: float | None) -> str:
    """The gesture content of action verb `lemma` given the (up to six) words after it."""
    handler = mg.GESTURE_VERBS[lemma]
    words = set(after[:6])
    if handler == "wave":
        if words & lx.FAREWELLS:
            return "byebye"
        if "both" in words or words & {"hands", "arms"}:
            return "wave-both-hands"
        return "wave-left-hand" if "left" in words else "wave-right-hand"
    if handler in ("raise", "raise-both", "raise-right"):
        if handler == "raise-both" or "both" in words or words & {"hands", "arms"}:
            return "raise-up-both-hands"
        return "raise-up-left-hand" if "left" in words else "raise-up-right-hand"
    if handler == "dance":
        long = "long" in words or (duration is not None and duration >= LONG_DANCE_S)
        return "dance-long" if long else "dance-short"
    if handler in ("say", "bye-noun"):
        return "bye"
    if handler == "show":
        return "guide"
    return handler


def turn(after: Sequence[str]) -> str | None:
    """'walk-turn-left' / 'walk-turn-right' for "... turns left", "turning to the right"."""
    for i, tok in enumerate(after):
        if tok in ("turn", "turns", "turning", "turned"):
            nxt = after[i + 1 : i + 4]
            if "left" in nxt:
                return "walk-turn-left"
            if "right" in nxt:
                return "walk-turn-right"
    return None


def sidestep(after: Sequence[str]) -> str | None:
    """'walk-left' / 'walk-right' for "steps left", "moves sideways to the right"; else None."""
    for i, tok in enumerate(after):
        if tok in ("left", "leftwards", "leftward"):
            return "walk-left"
        if tok in ("right", "rightwards", "rightward"):
            return "walk-right"
        if tok == "sideways":
            nxt = after[i + 1 : i + 4]
            return "walk-right" if "right" in nxt else "walk-left"
    return None
