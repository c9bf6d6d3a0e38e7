"""Quantities stated in motion language: a number (digits or words) and its unit.

"2 m", "2.5 metres", "three steps", "a few steps", "half a metre", "twenty-five seconds",
"0.5 m/s", "5 km/h", "90 degrees", "4 times", "twice", "a couple of times", "1e9 metres".
Each comes with its character span in the text it was read from, so the motion grammar
(motion_language.py) attaches it to the verb whose words contain it.

Why a small grammar of our own rather than a package: the motion language has about twenty
units, all of one of five kinds (distance, steps, speed, time, angle) plus counts, and the
numbers are small and often words. pint converts units well but parses none of the words;
quantulum3 and number-parser read numbers in words but are slow to import, loose about
units ("m" as "minute"), and bring their own models. A regular expression over the text
with the number words and units of motion_grammar.py reads all of them, in microseconds, with offsets.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import InvalidDuration

QuantityKind = Literal["distance", "steps", "speed", "time", "angle", "count"]

UNITS: dict[str, tuple[QuantityKind, float]] = mg.UNITS  # type: ignore[assignment]  # kinds as QuantityKind
COUNT_WORDS, VAGUE_AMOUNTS, TURN_PARTS = mg.COUNT_WORDS, mg.VAGUE_AMOUNTS, mg.TURN_PARTS

_WORD_NUMBERS = sorted((w for w in mg.NUMBER_WORDS if w not in ("a", "an", "couple", "few", "several")),
                       key=len, reverse=True)
_DIGITS = r"[-+\u2212]?(?:\d+(?:[.,]\d+)?|\.\d+)(?:e[-+]?\d+)?"
_WORDS = r"(?:" + "|".join(_WORD_NUMBERS) + r")(?:[- ](?:" + "|".join(_WORD_NUMBERS) + r"))*"
_VAGUE = "|".join(sorted(map(re.escape, VAGUE_AMOUNTS), key=len, reverse=True))
_FRACTION = r"(?:half an?|a half|one and a half|(?:a|an|one) quarter(?: of an?)?)"
_NUMBER = rf"(?P<num>{_DIGITS}|{_FRACTION}|{_WORDS}(?: and a half)?|an?|{_VAGUE})"
_UNIT = "|".join(sorted(map(re.escape, UNITS), key=len, reverse=True))
_QUANTITY = re.compile(rf"(?<![\w.]){_NUMBER}\s*(?:-\s*)?(?:(?:more|full|whole|long|short|small|big|"
                       rf"large|tiny|quick|slow)\s+)?(?P<unit>{_UNIT})(?![\w/])(?P<half>\s+and\s+a\s+half\b)?",
                       re.IGNORECASE)  # "a minute and a half"
_COUNT_WORD = re.compile(r"\b(?P<word>once|twice|thrice)\b", re.IGNORECASE)
_TURN_PART = re.compile(r"\b(?:an?\s+|one\s+)?(?P<part>three[- ]quarter|quarter|half|full|whole|complete)"
                        r"(?:\s+an?)?[- ]turn\b", re.IGNORECASE)
# durations said without a number, as the place readers read them (lexicon.py): "for a while",
# "for a few moments", "briefly"
_VAGUE_PHRASES = {" ".join(p): secs for p, secs in lx.VAGUE_DURATIONS.items()}
_VAGUE_TIME = re.compile(
    r"\b(?:for|lasting|during)\s+(?:(?:about|around|roughly|approximately|just|another|some)\s+)?(?P<phrase>"
    + "|".join(sorted(map(re.escape, _VAGUE_PHRASES), key=len, reverse=True)) + r")\b", re.IGNORECASE)
_BRIEF = re.compile(r"\b(?P<word>" + "|".join(lx.BRIEF_WORDS) + r")\b", re.IGNORECASE)


@dataclass(frozen=True)
class Quantity:
    kind: QuantityKind
    value: float  # in metres, steps, m/s, seconds, degrees or times (UNITS' factors applied)
    start: int  # character span in the text read, [start, end)
    end: int
    text: str  # as written, e.g. "three steps"


def number_value(words: str) -> float | None:
    """The value of a number written in digits or words ("2.5", "twenty-five", "a few",
    "half a", "one hundred"); None when it is none."""
    w = " ".join(words.lower().replace("\u2212", "-").split())
    if w in VAGUE_AMOUNTS:
        return VAGUE_AMOUNTS[w]
    if w in ("a", "an"):
        return 1.0
    if w.startswith("half") or w == "a half":
        return 0.5
    if w == "one and a half":
        return 1.5
    if "quarter" in w:
        return 0.25
    try:
        return float(w.replace(",", "."))
    except ValueError:
        pass
    half = w.endswith(" and a half")
    w = w.removesuffix(" and a half")
    total, current = 0.0, 0.0
    for part in re.split(r"[- ]", w):
        if part not in mg.NUMBER_WORDS:
            return None
        v = mg.NUMBER_WORDS[part]
        if v in (100.0, 1000.0):
            current = max(current, 1.0) * v
            if v == 1000.0:
                total, current = total + current, 0.0
        else:
            current += v
    return total + current + (0.5 if half else 0.0)


def quantities(text: str) -> list[Quantity]:
    """Every quantity in `text`, in order, with its span; the value may be negative or huge
    (the caller checks it against the limits and names the words)."""
    out: list[Quantity] = []
    for m in _QUANTITY.finditer(text):
        unit = m.group("unit").lower()
        kind, factor = UNITS[unit]
        num = m.group("num")
        value = number_value(num)
        if value is None:
            continue
        if kind == "time" and unit in ("s", "h") and not re.match(_DIGITS, num):
            continue  # "a s" is no duration
        if kind == "count" and unit == "time" and value != 1.0:
            continue  # "one time" only; "a long time" is a duration word
        if kind == "count" and unit == "time" and num.lower() in ("a", "an"):
            continue  # "a time"
        if m.group("half"):
            value += 0.5
        out.append(Quantity(kind, value * factor, m.start(), m.end(), m.group(0)))
    for m in _TURN_PART.finditer(text):
        part = m.group("part").lower().replace("-", " ")
        out.append(Quantity("angle", TURN_PARTS.get(part, TURN_PARTS.get(part.replace(" ", "-"), 360.0)),
                            m.start(), m.end(), m.group(0)))
    for m in _COUNT_WORD.finditer(text):
        out.append(Quantity("count", COUNT_WORDS[m.group("word").lower()], m.start(), m.end(), m.group(0)))
    timed = [q for q in out if q.kind == "time"]
    for m in _VAGUE_TIME.finditer(text):
        a, b = m.span("phrase")
        if not any(q.start < b and a < q.end for q in timed):  # "for a second": read above
            out.append(Quantity("time", _VAGUE_PHRASES[m.group("phrase").lower()], a, b, m.group("phrase")))
    if not any(q.kind == "time" for q in out):  # "briefly" where no time is said
        for m in _BRIEF.finditer(text):
            out.append(Quantity("time", lx.BRIEF_WORDS[m.group("word").lower()], m.start(), m.end(), m.group(0)))
            break
    out.sort(key=lambda q: q.start)
    return out


def stated_duration(tokens: list[str], max_step_s: float) -> tuple[float | None, int]:
    """(seconds stated in a clause's tokens or None, repetitions), read as the grammar reads
    them: "for 5 seconds", "for half a minute", "briefly", "twice", "a 10-second
    dance". InvalidDuration for a zero, negative or too long one."""
    qs = quantities(" ".join(tokens).replace("_", " "))
    counts = [q for q in qs if q.kind == "count" and q.value >= 1]
    reps = int(counts[-1].value) if counts else 1
    times = [q for q in qs if q.kind == "time"]
    if not times:
        return None, reps
    q = times[-1]
    if q.value <= 0:
        raise InvalidDuration(f"Duration must be positive: '{q.text}'.", "story")
    if q.value > max_step_s:
        raise InvalidDuration(
            f"Duration '{q.text}' ({q.value:g} s) exceeds the limit of {max_step_s:g} s per step.", "story")
    return q.value, reps


def distance_m(after: list[str]) -> float | None:
    """A sidestep's length: the first distance or step count said (a step 0.7 m), at most 5 m."""
    q = next((q for q in quantities(" ".join(after)) if q.kind in ("distance", "steps") and q.value > 0), None)
    if q is None:
        return None
    return min(q.value * (0.7 if q.kind == "steps" else 1.0), 5.0)
