"""Durations, counts and distances stated in a story clause's tokens (the rules parser's words).

"for 5 seconds", "for half a minute", "for a minute and a half", "for twenty-five seconds",
"in 8 seconds" (movements), "a 10-second dance", "briefly", "for a while", "twice", "three
times"; "3 metres", "two steps". Word lists in motion_grammar.py and lexicon.py.
"""

from __future__ import annotations

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import InvalidDuration

_VAGUE_BY_FIRST: dict[str, list[tuple[tuple[str, ...], float]]] = {}
for _phrase, _secs in lx.VAGUE_DURATIONS.items():
    _VAGUE_BY_FIRST.setdefault(_phrase[0], []).append((_phrase, _secs))


def stated_duration(span: list[str], movement: bool, max_step_s: float) -> tuple[float | None, int]:
    """(seconds stated in a clause's tokens or None, repetitions): "for 5 seconds", "for half a
    minute", "briefly", "twice", "a 10-second dance"; "in 8 seconds" only for a movement.
    InvalidDuration for a zero, negative or too long one."""
    reps = 1
    value: float | None = None
    phrase = ""
    i = 0
    while i < len(span):
        tok = span[i]
        if tok in lx.REPEAT_WORDS:
            reps = lx.REPEAT_WORDS[tok]
        if tok == "times" and i > 0:
            n = _number(span, i - 1, backwards=True)
            if n is not None and n >= 1:
                reps = int(n)
        if tok in lx.BRIEF_WORDS and value is None:
            value, phrase = lx.BRIEF_WORDS[tok], tok
        if tok in ("for", "in", "lasting", "during"):
            j = i + 1
            while j < len(span) and span[j] in ("about", "around", "roughly", "approximately",
                                                 "exactly", "nearly", "almost", "just",
                                                 "another", "over", "some", "precisely"):
                j += 1
            got = _duration_at(span, j)
            if got is not None and (tok != "in" or movement):
                value, phrase = got[0], " ".join(span[i : got[1]])
                i = got[1]
                continue
        i += 1
    if value is None:
        # "a 10 second dance": a number right before a unit, anywhere
        for j in range(len(span) - 1):
            if span[j][0] not in "-+0123456789":
                continue
            got = _duration_at(span, j)
            if got is not None:
                value, phrase = got[0], " ".join(span[j : got[1]])
                break
    if value is not None:
        if value <= 0:
            raise InvalidDuration(f"Duration must be positive: '{phrase}'.", "story")
        if value > max_step_s:
            raise InvalidDuration(
                f"Duration '{phrase}' ({value:g} s) exceeds the limit of {max_step_s:g} s "
                "per step.", "story")
    return value, reps


def distance_m(after: list[str]) -> float | None:
    for i, tok in enumerate(after[1:], 1):
        if tok in ("metres", "meters", "metre", "meter", "m", "steps", "step", "paces"):
            n = _number(after, i - 1, backwards=True)
            if n is not None and n > 0:
                return min(n * (0.7 if tok in ("steps", "step", "paces") else 1.0), 5.0)
    return None


def _number(tokens: list[str], i: int, backwards: bool = False) -> float | None:
    """The number word/digits at token i ("5", "five", "twenty" (+ "five")), or None."""
    tok = tokens[i]
    try:
        return float(tok)
    except ValueError:
        pass
    if tok in mg.NUMBER_WORDS and tok not in ("a", "an"):
        val = mg.NUMBER_WORDS[tok]
        if backwards and i > 0 and tokens[i - 1] in mg.NUMBER_WORDS and mg.NUMBER_WORDS[tokens[i - 1]] >= 20:
            val += mg.NUMBER_WORDS[tokens[i - 1]]
        return val
    return None


def _duration_at(span: list[str], j: int) -> tuple[float, int] | None:
    """Parse a duration starting at span[j]: (seconds, index after it) or None."""
    n = len(span)
    if j >= n:
        return None
    for phrase, secs in _VAGUE_BY_FIRST.get(span[j], ()):
        if tuple(span[j : j + len(phrase)]) == phrase:
            return secs, j + len(phrase)
    # half a minute / half an hour
    if span[j] == "half" and j + 2 < n and span[j + 1] in ("a", "an") and span[j + 2] in mg.UNIT_SECONDS:
        return 0.5 * mg.UNIT_SECONDS[span[j + 2]], j + 3
    value: float | None = None
    k = j
    if span[k] in ("a", "an"):
        value, k = 1.0, k + 1
        if k < n and span[k] in ("couple", "few"):
            value, k = mg.NUMBER_WORDS[span[k]], k + 1
            if k < n and span[k] == "of":
                k += 1
    else:
        try:
            value, k = float(span[k]), k + 1
        except ValueError:
            if span[k] in mg.NUMBER_WORDS:
                value, k = mg.NUMBER_WORDS[span[k]], k + 1
                # twenty five / twenty-five / one hundred
                if k < n and value >= 20 and span[k] in mg.NUMBER_WORDS and mg.NUMBER_WORDS[span[k]] < 10:
                    value, k = value + mg.NUMBER_WORDS[span[k]], k + 1
                elif k < n and span[k] in ("hundred", "thousand"):
                    value, k = value * mg.NUMBER_WORDS[span[k]], k + 1
            elif "-" in span[k]:
                a, _, b = span[k].partition("-")
                if a in mg.NUMBER_WORDS and b in mg.NUMBER_WORDS:
                    value, k = mg.NUMBER_WORDS[a] + mg.NUMBER_WORDS[b], k + 1
    if value is None:
        return None
    if k < n and span[k] == "and_a_half":
        value, k = value + 0.5, k + 1
    if k < n and span[k] in ("more", "full", "whole", "long", "short"):
        k += 1
    if k >= n or span[k] not in mg.UNIT_SECONDS:
        return None
    unit = mg.UNIT_SECONDS[span[k]]
    k += 1
    if k < n and span[k] == "and_a_half":
        value, k = value + 0.5, k + 1
    return value * unit, k
