"""The LLM's answer: its JSON schema, built from the story's own words, and its reading into Steps.

A small model (SmolLM2-135M) does well what a constrained decoder narrows to a choice: which
words of the story a motion is told in, which motion of a short list it is, which way, which of
the story's number words and unit words go with it. It does badly what asks it to write or
compute (it copies a worked example, it turns "150 cm" into 150). So every free field is an
enum of the story's words or of the vocabulary:

  quote    the words of the story the step comes from (an array of the story's words)
  do       the motion: a gait (walk, run, dash), a gesture or one of the database's captions
           near the story, `turn`, `stand`, or `other` (a motion not listed: named back to the
           user by the open-vocabulary check, never swapped for a listed one)
  way      a gait's way: forward, backward, left, right (sideways), to (a place), back (to where
           it started), around (about, and back); a turn's: left, right, around
  place    a gait's destination: one of the scene's places the story may name
  amounts  [{n, unit}]: the number word and the unit word of each quantity, as the story
           writes them (no such field for a story without a number word) ("six", "meters"); their values and kinds are read here with the
           scheduler's one number and unit table (quantities.py), and checked against the same
           limits as the rules' (a number over one is refused, naming it, as the rules refuse it)
  pace     slow, normal, fast (the rules' speed factors of "slowly" and "quickly")
  style    one of the styles, or null
  while    a gait's gesture performed at the same time (an upper-body layer), or null

Each `do` group has its own form (anyOf), so a constrained decoder cannot give a gesture a way or
a gait a count. What the answer asks that the plan cannot do is named in the warnings (`LLM:`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from proto.v1.plan import Scene
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import InvalidDuration, InvalidRequest
from services.scheduler.domain.locations import normalize_name
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.open_vocabulary import OPEN
from services.scheduler.domain.quantities import number_value
from services.scheduler.domain.steps import Step
from services.scheduler.domain.vocabulary import (
    ALL_ACTIONS,
    GESTURE_ACTIONS,
    STYLES,
    canonical_style,
    vocabulary_captions,
)

GAITS = ("walk", "run", "dash")
MOVE_WAYS = ("forward", "backward", "left", "right", "to", "back", "around")
TURN_WAYS = ("left", "right", "around")
PACES = {"slow": mg.SPEED_WORDS["slowly"], "normal": 1.0, "fast": mg.SPEED_WORDS["quickly"]}
DIRECTION_DEG = {"forward": 0.0, "backward": 180.0, "left": 90.0, "right": -90.0}
MAX_QUOTE_WORDS = 16  # a step's quote: a clause, not the story again
MAX_AMOUNTS = 3
MAX_WORD_ENUM = 400  # a longer story's quote is free text (its words would make a grammar too large)
_WORD = re.compile(r"[-+]?\d+(?:[.,]\d+)?(?:e[-+]?\d+)?|[^\W\d_][\w'/°-]*|°", re.IGNORECASE)


class AnswerError(ValueError):
    """An answer the schema allows but the plan cannot take (the model is asked again)."""


def story_words(story: str) -> list[str]:
    """The story's words, each once, in order: what a quote may be made of."""
    return list(dict.fromkeys(_WORD.findall(story)))


def number_words(words: list[str]) -> list[str]:
    """The words that are numbers ("3", "2.5", "six", "twice", "few", "half")."""
    out = []
    for w in words:
        low = w.lower()
        if low in ("a", "an"):  # "a person": no amount; "a step" is the gait's one step by default
            continue
        if low in mg.COUNT_WORDS or low == "half" or number_value(low) is not None:
            out.append(w)
    return out


def unit_words(words: list[str]) -> list[str]:
    """The words that are units of a quantity (metres, steps, seconds, degrees, times...)."""
    return [w for w in words if w.lower() in mg.UNITS]


def custom_captions(vocabulary: list[str] | None) -> list[str]:
    """The vocabulary's captions the built-in contents do not name (a studio's own actions)."""
    builtin = set(ALL_ACTIONS) | set(vocabulary_captions())
    return [c for c in (vocabulary or []) if c not in builtin][:200]


def _nullable(values: list[str]) -> dict:
    return {"anyOf": [{"type": "string", "enum": values}, {"type": "null"}]} if values else {"type": "null"}


def answer_schema(story: str, places: list[str], captions: list[str], max_items: int) -> dict:
    """The JSON schema of the answer for `story`: `places` the scene's names it may go to,
    `captions` the database's own actions offered, at most `max_items` steps."""
    words = story_words(story)
    if words and len(words) <= MAX_WORD_ENUM:
        quote: dict = {"type": "array", "items": {"type": "string", "enum": words}, "minItems": 1,
                       "maxItems": MAX_QUOTE_WORDS}
    else:
        quote = {"type": "string", "maxLength": 200}
    numbers, units = number_words(words), unit_words(words)
    # a story without a number word gets no amounts field: nothing to choose, no tokens spent
    amounts = {"amounts": {"type": "array", "maxItems": MAX_AMOUNTS, "items": {
        "type": "object", "additionalProperties": False, "required": ["n", "unit"],
        "properties": {"n": {"type": "string", "enum": numbers}, "unit": _nullable(units)}}}} if numbers else {}
    gestures = list(GESTURE_ACTIONS) + list(captions)
    style = _nullable(list(STYLES))

    def form(do: list[str], **props: dict) -> dict:
        properties = {"quote": quote, "do": {"type": "string", "enum": do}, **props}
        return {"type": "object", "additionalProperties": False, "required": list(properties),
                "properties": properties}

    move = {"way": {"type": "string", "enum": list(MOVE_WAYS)}}
    if places:
        move["place"] = _nullable(list(places))
    move |= amounts | {"pace": {"type": "string", "enum": list(PACES)}, "style": style,
                       "while": _nullable(gestures)}
    forms = [
        form(list(GAITS), **move),
        form(gestures, **amounts, style=style),
        form(["turn"], way={"type": "string", "enum": list(TURN_WAYS)}, **amounts),
        form(["stand"], **amounts),
        form(["other"]),
    ]
    steps = {"type": "array", "minItems": 1, "maxItems": max_items, "items": {"anyOf": forms}}
    return {"type": "object", "additionalProperties": False, "required": ["steps"], "properties": {"steps": steps}}


def quote_spans(story: str, quotes: list[str | None]) -> list[tuple[int, int] | None]:
    """Characters [start, end) of each quote in `story`: found case-insensitively, its words
    apart by anything but a word character, the first match at or after the previous quote's
    start (a story is told in order), else the first anywhere; None for no quote or one the story
    does not contain (the model's words out of order)."""
    spans: list[tuple[int, int] | None] = []
    at = 0
    for quote in quotes:
        words = re.findall(r"\S+", (quote or "").strip(" .,;:!?\"'"))
        if not words:
            spans.append(None)
            continue
        pattern = re.compile(r"\W*".join(re.escape(w) for w in words), re.IGNORECASE)
        found = pattern.search(story, at) or pattern.search(story)
        spans.append(None if found is None else (found.start(), found.end()))
        if found is not None:
            at = found.start()
    return spans


@dataclass
class Reading:
    """The Steps of an answer and what it asked that the plan does otherwise."""

    steps: list[Step]
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Amount:
    kind: str  # distance, steps, speed, time, angle, count
    value: float  # metres, steps, m/s, seconds, degrees, times
    text: str  # as the story writes it


def _amounts(raw: object, where: str) -> list[Amount]:
    out: list[Amount] = []
    for a in raw if isinstance(raw, list) else []:
        if not isinstance(a, dict):
            raise AnswerError(f"{where}.amounts: an amount is not an object")
        n, unit = str(a.get("n") or ""), a.get("unit")
        low = n.lower()
        if low in mg.COUNT_WORDS:
            out.append(Amount("count", mg.COUNT_WORDS[low], n))
            continue
        value = 0.5 if low == "half" else number_value(low)
        if value is None:
            raise AnswerError(f"{where}.amounts: '{n}' is not a number")
        if unit is None:
            out.append(Amount("", value, n))
            continue
        kind, factor = mg.UNITS.get(str(unit).lower(), ("", 1.0))
        out.append(Amount(kind, value * factor, f"{n} {unit}"))
    return out


def _take(amounts: list[Amount], kinds: tuple[str, ...], bare: str | None) -> dict[str, Amount]:
    """The first amount of each kind; an amount without a unit counts as `bare`."""
    got: dict[str, Amount] = {}
    for a in amounts:
        kind = a.kind or bare
        if kind in kinds and kind not in got:
            got[kind] = a
    return got


class AnswerReader:
    """Reads an answer's steps into Steps, checked against the scene and the limits."""

    def __init__(self, story: str, scene: Scene, limits: MotionLimits, captions: list[str]) -> None:
        self.story = story
        self.limits = limits
        self.captions = captions
        self.places: dict[str, str] = {}
        for loc in scene.locations:
            for name in [loc.name, *loc.aliases]:
                self.places[normalize_name(name)] = loc.name

    def read(self, answer: object) -> Reading:
        if not isinstance(answer, dict) or not isinstance(answer.get("steps"), list):
            raise AnswerError("the answer is not an object with a 'steps' list")
        quotes = [_quote_text(s.get("quote")) if isinstance(s, dict) else None for s in answer["steps"]]
        spans = quote_spans(self.story, quotes)
        reading = Reading([])
        for i, raw in enumerate(answer["steps"]):
            if not isinstance(raw, dict):
                raise AnswerError(f"steps[{i}] is not an object")
            span, quote = spans[i], quotes[i] or ""
            words = self.story[span[0]:span[1]] if span is not None else quote
            got = self._step(raw, f"steps[{i}]", words, reading.warnings)
            reading.steps += [replace(st, span=span, source=words or st.source,
                                      layer=None if st.layer is None else replace(st.layer, span=span))
                              for st in got]
        if not reading.steps:
            raise AnswerError("no steps")
        return reading

    def _step(self, raw: dict, where: str, words: str, warnings: list[str]) -> list[Step]:
        do = raw.get("do")
        style = self._style(raw.get("style"), where)
        amounts = _amounts(raw.get("amounts"), where)
        if do in GAITS:
            return [self._move(raw, str(do), style, amounts, where, words, warnings)]
        if do == "turn":
            return [self._turn(raw, amounts, where)]
        if do == "stand":
            time = _take(amounts, ("time",), "time").get("time")
            return [Step("stand", "stand", None, None, self._seconds(time))]
        if do == "other":  # a motion the list lacks: matched to a caption or named as missing
            phrase = _phrase(words)
            return [Step("action", OPEN, None, None, None, source=words, text=phrase)]
        if isinstance(do, str):
            gesture = self._gesture(do, style, where)
            got = _take(amounts, ("count", "time"), "count")
            count = self._count(got.get("count"))
            duration = self._seconds(got.get("time"))
            return [replace(gesture, duration_s=duration) for _ in range(count)]
        raise AnswerError(f"{where}.do is missing")

    def _move(self, raw: dict, gait: str, style: str | None, amounts: list[Amount], where: str, words: str,
              warnings: list[str]) -> Step:
        way = raw.get("way")
        if way not in MOVE_WAYS:
            raise AnswerError(f"{where}.way '{way}' is not one of {', '.join(MOVE_WAYS)}")
        pace = raw.get("pace") or "normal"
        if pace not in PACES:
            raise AnswerError(f"{where}.pace '{pace}' is not one of {', '.join(PACES)}")
        factor = PACES[pace]
        got = _take(amounts, ("distance", "steps", "speed", "time"), None)
        duration = self._seconds(got.get("time"))
        speed = self._limit(got.get("speed"), self.limits.max_speed_mps, "speed", " m/s")
        distance = self._limit(got.get("distance"), self.limits.max_distance_m, "distance", " m")
        steps = self._limit(got.get("steps"), self.limits.max_steps, "steps", " steps")
        place = raw.get("place")
        layer = None
        if raw.get("while") is not None:
            layer = self._gesture(str(raw["while"]), None, f"{where}.while")
        location = None
        if place is not None:
            location = self.places.get(normalize_name(str(place)))
            if location is None:
                raise AnswerError(f"{where}.place '{place}' is not a scene location")
        if location is not None:
            if way != "to":
                warnings.append(f"LLM: '{words}': way '{way}' with the place '{location}'; went to the place.")
            step = Step("locomotion", gait, style, location, duration, factor)
        elif way == "back" and distance is None and steps is None:
            step = Step("locomotion", gait, style, None, duration, factor, to_start=True)
        elif way == "around":
            step = Step("wander", gait, style, None, duration, factor)
        else:
            if way == "to":
                warnings.append(f"LLM: '{words}': 'to' without a place of the scene; walked forward.")
            deg = DIRECTION_DEG.get(way if way != "back" else "backward", 0.0)
            step = Step("relative", gait, style, None, duration, factor, direction_deg=deg,
                        distance_m=None if distance is None else distance.value,
                        steps=None if steps is None else steps.value,
                        speed_mps=None if speed is None else speed.value)
        return replace(step, layer=layer)

    def _turn(self, raw: dict, amounts: list[Amount], where: str) -> Step:
        way = raw.get("way")
        if way not in TURN_WAYS:
            raise AnswerError(f"{where}.way '{way}' is not one of {', '.join(TURN_WAYS)}")
        angle = self._limit(_take(amounts, ("angle",), "angle").get("angle"), self.limits.max_turn_deg, "turn",
                            " degrees")
        deg = angle.value if angle is not None else (180.0 if way == "around" else 90.0)
        return Step("turn", "turn", None, None, None, turn_deg=-deg if way == "right" else deg)

    def _gesture(self, action: str, style: str | None, where: str) -> Step:
        if action in self.captions:  # the database's own action: open_vocabulary resolves it
            return Step("action", OPEN, style, None, None, text=action, source=action)
        if action not in GESTURE_ACTIONS:
            raise AnswerError(f"{where} '{action}' is not a gesture")
        return Step("action", action, style)

    def _style(self, raw: object, where: str) -> str | None:
        if raw is None:
            return None
        style = canonical_style(str(raw))
        if style is None:
            raise AnswerError(f"{where}.style '{raw}' is not a style name")
        return None if style == "normal" else style

    def _seconds(self, a: Amount | None) -> float | None:
        if a is None:
            return None
        if not a.value > 0:
            raise InvalidDuration(f"Duration must be positive: '{a.text}'.", "story")
        if a.value > self.limits.max_step_s:
            raise InvalidDuration(f"Duration '{a.text}' ({a.value:g} s) exceeds the limit of "
                                  f"{self.limits.max_step_s:g} s per step.", "story")
        return a.value

    def _count(self, a: Amount | None) -> int:
        n = self._limit(a, float(self.limits.max_repeats), "repetitions", "")
        return 1 if n is None else max(1, int(round(n.value)))

    @staticmethod
    def _limit(a: Amount | None, limit: float, what: str, unit: str) -> Amount | None:
        """The story's own number over a limit is refused as the rules refuse it (422 naming it)."""
        if a is None:
            return None
        if not a.value > 0:
            raise InvalidRequest(f"The {what} '{a.text}' must be positive.", "story")
        if a.value > limit:
            raise InvalidRequest(f"The {what} '{a.text}' exceeds the limit of {limit:g}{unit} per step.", "story")
        return a


def _quote_text(raw: object) -> str | None:
    if isinstance(raw, list):
        return " ".join(str(w) for w in raw)
    return raw if isinstance(raw, str) else None


_SUBJECT = frozenset("a an the person man woman someone somebody he she they it his her their boy girl child "
                     "kid".split())


def _phrase(words: str) -> str:
    """An `other` motion's words without the subject before its verb ("a person jumps" -> "jumps")."""
    tokens = words.split()
    while len(tokens) > 1 and tokens[0].lower() in _SUBJECT:
        tokens = tokens[1:]
    return " ".join(tokens)
