"""The LLM's answer: its JSON schema, built from the story's own words, and its reading into Steps.

A small model (SmolLM2-135M) does best what a constrained decoder narrows to a short choice:
which words of the story a motion is told in, which of a few motions it is, which of the
story's words say its way, number and unit. It does badly what asks it to write or compute (it
copied a worked example into 134 of 136 answers; it turns "150 cm" into 150). So every field is
an enum of the story's words or of the vocabulary, and a field with nothing to choose from in
this story is left out:

  quote    the words of the story the step comes from (an array of the story's words)
  do       the motion: the gaits (walk, run, dash) and gestures the story's verbs may name in
           the rules' lexicon (motion_grammar: "jogs" -> run, "waves" -> the waves and
           farewells, the model choosing among them), the database's captions near the story,
           `turn`, `stand` (where a turn or stance verb is in the story), or `other` (a motion
           not listed: matched to a caption or named back to the user by the open-vocabulary
           check, never swapped for a listed one)
  way      the story's word of a move's or a turn's way (forward, backwards, left, back,
           around...) or none
  place    a gait's destination: one of the scene's places the story may name; a gesture's or a
           stand's: where it is done ("waits at the bench": walked to first), one of the places
           the story puts after at, by, near or beside, kept only where its own clause names it
           (else it would send the character there before the walk the story tells)
  amounts  [{n, unit}]: the number word and the unit word of each quantity, as the story
           writes them ("six", "meters"); their values and kinds are read here with the
           scheduler's one number and unit table (quantities.py), and checked against the same
           limits as the rules' (a number over one is refused, naming it, as the rules refuse it)
  pace     the story's speed word ("slowly": the rules' factor of it) or normal
  style    the story's word that names a style, or null
  while    a gait's gesture performed at the same time (an upper-body layer), or null

Each `do` group has its own form (anyOf), so a constrained decoder cannot give a gesture a way or
a gait a count. AnswerReader checks the answer and repairs what it can, naming each repair in
the warnings (`LLM: ...`); what it cannot take is asked again (llm.py).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from proto.v1.plan import Scene
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import InvalidDuration, InvalidRequest
from services.scheduler.domain.llm_context import STOP_WORDS as _STOP
from services.scheduler.domain.locations import LocationIndex, normalize_name
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.open_vocabulary import OPEN, base_form
from services.scheduler.domain.quantities import number_value, quantities
from services.scheduler.domain.speeds import FORWARD_GAITS
from services.scheduler.domain.steps import Step
from services.scheduler.domain.vocabulary import (
    ALL_ACTIONS,
    GESTURE_ACTIONS,
    canonical_style,
    vocabulary_captions,
)

DIRECTION_DEG = {"forward": 0.0, "backward": 180.0, "left": 90.0, "right": -90.0}
MAX_QUOTE_WORDS = 16  # a step's quote: a clause, not the story again
MAX_AMOUNTS = 3
MAX_WORD_ENUM = 400  # a longer story's quote is free text (its words would make a grammar too large)
_WORD = re.compile(r"[-+]?\d+(?:[.,]\d+)?(?:e[-+]?\d+)?|[^\W\d_][\w'/°-]*|°", re.IGNORECASE)


class AnswerError(ValueError):
    """An answer the schema allows but the plan cannot take (the model is asked again)."""


def story_words(story: str) -> list[str]:
    """The story's words, each once, in order."""
    return list(dict.fromkeys(_WORD.findall(story)))


def quote_words(story: str) -> list[str]:
    """The story's words a quote may hold: not its articles, possessives and subject words (a
    small model starts a quote there, "a person", and never reaches the verb)."""
    return [w for w in story_words(story) if w.lower() not in _QUOTE_SKIP]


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


# the contents a verb of the rules' lexicon may mean (its family: which hand, which farewell is the model's choice)
_FAMILIES: dict[str, tuple[str, ...]] = {
    "wave": ("wave-right-hand", "wave-left-hand", "wave-both-hands", "bye", "byebye"),
    "raise": ("raise-up-right-hand", "raise-up-left-hand", "raise-up-both-hands"),
    "raise-both": ("raise-up-both-hands",), "raise-right": ("raise-up-right-hand",),
    "dance": ("dance-short", "dance-long"), "say": ("bye", "byebye"), "bye-noun": ("bye", "byebye"),
    "show": ("guide",),
}
_WAYS: dict[str, str] = {w: "forward" for w in mg.FORWARD_WORDS} | {w: "backward" for w in mg.BACKWARD_WORDS} | {
    w: "left" for w in mg.LEFT_WORDS} | {w: "right" for w in mg.RIGHT_WORDS} | {"back": "back", "around": "around",
                                                                                "round": "around", "about": "around"}
TURN_WAYS = ("left", "right", "around")


@dataclass(frozen=True)
class Candidates:
    """What a story's words may mean: the contents its verbs name in the rules' lexicon
    (motion_grammar), its way, pace and style words. The model chooses among them; a story
    whose verbs the lexicon does not know still offers `other`."""

    gaits: list[str]
    gestures: list[str]
    turn: bool
    stand: bool
    ways: list[str]  # the story's own words of a way (forward, backwards, left, back, around...)
    paces: list[str]  # its speed words (slowly, quickly...)
    styles: list[str]  # its style words that name a style (happy, old, tired...)


def candidates(story: str, captions: list[str]) -> Candidates:
    words = story_words(story)
    lemmas = {w.lower() for w in words} | {base_form(w.lower()) for w in words}
    gaits = {mg.LOCOMOTION_VERBS[lemma][0] for lemma in lemmas if lemma in mg.LOCOMOTION_VERBS}
    families = [_FAMILIES.get(mg.GESTURE_VERBS[lemma], (mg.GESTURE_VERBS[lemma],))
                for lemma in sorted(lemmas) if lemma in mg.GESTURE_VERBS]
    gestures = [g for g in GESTURE_ACTIONS if any(g in f for f in families)] + list(captions)
    return Candidates(
        gaits=[g for g in FORWARD_GAITS if g in {"walk" if a.startswith("walk") else a for a in gaits}],
        gestures=gestures,
        turn=bool(lemmas & (mg.TURN_VERBS | {"u-turn"})),
        stand=bool(lemmas & mg.STANCE_VERBS),
        ways=list(dict.fromkeys(w for w in words if w.lower() in _WAYS)),
        paces=list(dict.fromkeys(w for w in words if w.lower() in mg.SPEED_WORDS)),
        styles=list(dict.fromkeys(st for w in words if (st := canonical_style(w.lower())) not in (None, "normal"))),
    )


def _word_kinds(text: str) -> dict[str, frozenset[str]]:
    """Each word of `text` (lower case) whose verb means a motion in the rules' lexicon -> the
    kinds it may mean (gait, gesture, turn, stand)."""
    out: dict[str, frozenset[str]] = {}
    for w in story_words(text):
        low = w.lower()
        lemmas = {low, base_form(low)}
        kinds = {kind for kind, verbs in (("gait", mg.LOCOMOTION_VERBS), ("gesture", mg.GESTURE_VERBS),
                                          ("turn", mg.TURN_VERBS | {"u-turn"}), ("stand", mg.STANCE_VERBS))
                 if lemmas & set(verbs)}
        if kinds:
            out[low] = frozenset(kinds)
    return out


def _may_quote(kinds: frozenset[str], kind: str, word: str) -> bool:
    """Whether a step of motion `kind` may quote a word whose verb means `kinds` (none: any
    step may): its own kind; a gait also a gesture's -ing form (done while walking); `other`
    none of the lexicon's verbs."""
    return not kinds or kind in kinds or (kind == "gait" and "gesture" in kinds and word.lower().endswith("ing"))


def _nullable(values: list[str]) -> dict:
    return {"anyOf": [{"type": "string", "enum": values}, {"type": "null"}]} if values else {"type": "null"}


def answer_schema(story: str, places: list[str], captions: list[str], max_items: int,
                  places_at: list[str] | None = None, motion_text: str | None = None) -> dict:
    """The JSON schema of the answer for `story`: `places` the scene's names it may go to,
    `places_at` those it says something is done at (llm_prompt.places_at), `captions` the
    database's own actions offered, at most `max_items` steps; `motion_text` the story's words
    its motions, ways and paces are read from (default the story; llm.py leaves the place names
    out: "the bus stop" names no stopping). A field with nothing to choose from in this story is
    left out (no tokens spent on it)."""
    words = story_words(story)
    quoted = quote_words(story)
    verb_text = story if motion_text is None else motion_text
    can = candidates(verb_text, captions)
    kinds = _word_kinds(verb_text)

    def quote_for(kind: str) -> dict | None:
        """A step's quote: the story's words, less those whose verb means a motion of another
        kind (a kick's step cannot quote "walks"; a gait's may quote "waving", its gesture
        done meanwhile); None when no word is left."""
        if not quoted or len(quoted) > MAX_WORD_ENUM:
            return {"type": "string", "maxLength": 200}
        mine = [w for w in quoted if _may_quote(kinds.get(w.lower(), frozenset()), kind, w)]
        return {"type": "array", "items": {"type": "string", "enum": mine}, "minItems": 1,
                "maxItems": MAX_QUOTE_WORDS} if mine else None
    numbers, units = number_words(words), unit_words(words)
    amounts = {"amounts": {"type": "array", "maxItems": MAX_AMOUNTS, "items": {
        "type": "object", "additionalProperties": False, "required": ["n", "unit"],
        "properties": {"n": {"type": "string", "enum": numbers}, "unit": _nullable(units)}}}} if numbers else {}
    style = {"style": _nullable(can.styles)} if can.styles else {}
    place_at = {"place": _nullable(list(places_at))} if places_at else {}

    def form(do: list[str], kind: str, **props: dict) -> dict | None:
        quote = quote_for(kind)
        if quote is None:
            return None
        properties = {"quote": quote, "do": {"type": "string", "enum": do}, **props}
        return {"type": "object", "additionalProperties": False, "required": list(properties),
                "properties": properties}

    forms = []
    if can.gaits:
        move: dict[str, dict] = {"way": {"type": "string", "enum": [*can.ways, "none"]}}
        if places:
            move["place"] = _nullable(list(places))
        move |= amounts
        if can.paces:
            move["pace"] = {"type": "string", "enum": [*can.paces, "normal"]}
        move |= style
        if can.gestures:
            move["while"] = _nullable(can.gestures)
        forms.append(form(can.gaits, "gait", **move))
    if can.gestures:
        forms.append(form(can.gestures, "gesture", **place_at, **amounts, **style))
    if can.turn:
        turn_ways = [w for w in can.ways if _WAYS[w.lower()] in TURN_WAYS]
        forms.append(form(["turn"], "turn", way={"type": "string", "enum": [*turn_ways, "none"]}, **amounts))
    if can.stand:
        forms.append(form(["stand"], "stand", **place_at, **amounts))
    forms.append(form(["other"], "other"))
    kept = [f for f in forms if f is not None]
    steps = {"type": "array", "minItems": 1, "maxItems": max_items, "items": {"anyOf": kept}}
    return {"type": "object", "additionalProperties": False, "required": ["steps"], "properties": {"steps": steps}}


def quote_spans(story: str, quotes: list[str | None]) -> list[tuple[int, int] | None]:
    """Characters [start, end) of each quote in `story`: found case-insensitively, its words
    apart by anything but a word character (else by up to three words); the first match after
    the previous quote (a story is told in order: "bows, then bows again"), else at or after the
    previous quote's start, else the first anywhere; failing all, its first word's span; None for
    no quote or a first word the story does not contain."""
    spans: list[tuple[int, int] | None] = []
    start = end = 0
    for quote in quotes:
        words = re.findall(r"\S+", (quote or "").strip(" .,;:!?\"'"))
        if not words:
            spans.append(None)
            continue
        escaped = [re.escape(w) for w in words]
        found = None
        for pattern in (r"\W*".join(escaped),  # the quote as the story has it, else with up to three words
                        r"\W*(?:[\w'-]+\W+){0,3}?".join(escaped),  # between (the articles it leaves out)
                        rf"(?<!\w){escaped[0]}(?!\w)"):  # else where its first word is
            compiled = re.compile(pattern, re.IGNORECASE)
            found = compiled.search(story, end) or compiled.search(story, start) or compiled.search(story)
            if found is not None:
                break
        spans.append(None if found is None else (found.start(), found.end()))
        if found is not None:
            start, end = found.start(), found.end()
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
        self.index = LocationIndex(scene)
        self.places: dict[str, str] = {}
        for loc in scene.locations:
            for name in [loc.name, *loc.aliases]:
                self.places[normalize_name(name)] = loc.name

    def read(self, answer: object) -> Reading:
        """The answer's steps, checked: a step whose quote names no motion (only articles, numbers,
        units, way words or place names) or repeats the words of the step before with a motion of the same
        kind (_kind_of) is left out; a step given no amounts takes those its clause states (its words up to the next
        step's, in its sentence), read with the scheduler's quantity reader. Each repair is named
        in the warnings (by step number: a warning quoting the story would name its words as if
        they were left out)."""
        if not isinstance(answer, dict) or not isinstance(answer.get("steps"), list):
            raise AnswerError("the answer is not an object with a 'steps' list")
        raws = answer["steps"]
        for i, raw in enumerate(raws):
            if not isinstance(raw, dict):
                raise AnswerError(f"steps[{i}] is not an object")
        quotes = [_quote_text(raw.get("quote")) for raw in raws]
        spans = quote_spans(self.story, quotes)
        reading = Reading([])
        kept: list[int] = []
        for i, raw in enumerate(raws):
            if not _names_a_motion(self.index.without_names(quotes[i] or "")):
                reading.warnings.append(f"LLM: step {i + 1} of its answer quotes no motion word; left out.")
                continue
            prev = kept[-1] if kept else None
            here, there = spans[i], None if prev is None else spans[prev]
            if prev is not None and here is not None and there is not None \
                    and _kind_of(raws[prev].get("do")) == _kind_of(raw.get("do")) and _within(here, there):
                reading.warnings.append(f"LLM: step {i + 1} of its answer repeats step {prev + 1}'s words and "
                                        "motion; left out.")
                continue
            kept.append(i)
        for n, i in enumerate(kept):
            span, quote = spans[i], quotes[i] or ""
            words = self.story[span[0]:span[1]] if span is not None else quote
            nxt = spans[kept[n + 1]] if n + 1 < len(kept) else None
            clause = words if span is None else _clause(self.story, span, nxt)
            got = self._step(raws[i], f"steps[{i}]", words, reading.warnings, clause, i + 1)
            reading.steps += [replace(st, span=span, source=words or st.source,
                                      layer=None if st.layer is None else replace(st.layer, span=span))
                              for st in got]
        if not reading.steps:
            raise AnswerError("no step names a motion")
        return reading

    def _step(self, raw: dict, where: str, words: str, warnings: list[str], clause: str, number: int) -> list[Step]:
        do = raw.get("do")
        style = self._style(raw.get("style"), where)
        amounts = _amounts(raw.get("amounts"), where)
        if not amounts and do not in ("other", None):
            stated = [Amount(q.kind, q.value, q.text) for q in quantities(clause)]
            if stated:
                amounts = stated
                warnings.append(f"LLM: step {number} of its answer gives no amounts; its clause states "
                                + ", ".join(f"'{a.text}'" for a in stated) + ".")
        if do in FORWARD_GAITS:
            return [self._move(raw, str(do), style, amounts, where, words, warnings)]
        if do == "turn":
            return [self._turn(raw, amounts, where)]
        if do == "stand":
            time = _take(amounts, ("time",), "time").get("time")
            return [Step("stand", "stand", None, self._place_here(raw, where, clause, warnings, number),
                         self._seconds(time))]
        if do == "other":  # a motion the list lacks: matched to a caption or named as missing
            phrase = _phrase(words)
            return [Step("action", OPEN, None, None, None, source=words, text=phrase)]
        if isinstance(do, str):
            gesture = self._gesture(do, style, where)
            got = _take(amounts, ("count", "time"), "count")
            count = self._count(got.get("count"))
            duration = self._seconds(got.get("time"))
            location = self._place_here(raw, where, clause, warnings, number)
            return [replace(gesture, duration_s=duration, location=location) for _ in range(count)]
        raise AnswerError(f"{where}.do is missing")

    def _move(self, raw: dict, gait: str, style: str | None, amounts: list[Amount], where: str, words: str,
              warnings: list[str]) -> Step:
        way = _way(raw.get("way"), where)
        pace = raw.get("pace")
        factor = 1.0 if pace in (None, "normal") else mg.SPEED_WORDS.get(str(pace).lower())
        if factor is None:
            raise AnswerError(f"{where}.pace '{pace}' is not a speed word")
        got = _take(amounts, ("distance", "steps", "speed", "time"), None)
        duration = self._seconds(got.get("time"))
        speed = self._limit(got.get("speed"), self.limits.max_speed_mps, "speed", " m/s")
        distance = self._limit(got.get("distance"), self.limits.max_distance_m, "distance", " m")
        steps = self._limit(got.get("steps"), self.limits.max_steps, "steps", " steps")
        place = raw.get("place")
        layer = None
        if raw.get("while") is not None:
            layer = self._gesture(str(raw["while"]), None, f"{where}.while")
        location = self._location(place, where)
        if location is not None:
            if way not in (None, "forward"):
                warnings.append(f"LLM: '{words}': the way '{raw.get('way')}' with the place '{location}'; "
                                "went to the place.")
            step = Step("locomotion", gait, style, location, duration, factor)
        elif way == "back" and distance is None and steps is None:
            step = Step("locomotion", gait, style, None, duration, factor, to_start=True)
        elif way == "around" and distance is None and steps is None:
            step = Step("wander", gait, style, None, duration, factor)
        else:
            deg = DIRECTION_DEG.get("backward" if way == "back" else (way or "forward"), 0.0)
            step = Step("relative", gait, style, None, duration, factor, direction_deg=deg,
                        distance_m=None if distance is None else distance.value,
                        steps=None if steps is None else steps.value,
                        speed_mps=None if speed is None else speed.value)
        return replace(step, layer=layer)

    def _location(self, place: object, where: str) -> str | None:
        if place is None:
            return None
        location = self.places.get(normalize_name(str(place)))
        if location is None:
            raise AnswerError(f"{where}.place '{place}' is not a scene location")
        return location

    def _place_here(self, raw: dict, where: str, clause: str, warnings: list[str], number: int) -> str | None:
        """A gesture's or a stand's place, where its own clause names it; else none (named in the
        warnings: "waves, then walks to the bench" must not walk to the bench before waving)."""
        location = self._location(raw.get("place"), where)
        if location is None:
            return None
        named = {self.index.match(clause[a:b]) for a, b in self.index.char_spans(clause)}
        if location in {m.name for m in named if m is not None}:
            return location
        warnings.append(f"LLM: step {number} of its answer puts it at '{location}', which its clause does not "
                        "name; done where the character is.")
        return None

    def _turn(self, raw: dict, amounts: list[Amount], where: str) -> Step:
        way = _way(raw.get("way"), where)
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


_SUBJECT = frozenset("a an the person man woman someone somebody he she they it his her their boy girl child "
                     "kid".split())


_QUOTE_SKIP = _SUBJECT | frozenset("its my your our".split())
_NOT_MOTION = (frozenset(_STOP) | frozenset(_WAYS) | frozenset(mg.UNITS) | frozenset(mg.NUMBER_WORDS)
               | frozenset(mg.COUNT_WORDS) | frozenset(mg.SPEED_WORDS) | frozenset(mg.SIDE_WORDS) | _SUBJECT
               | frozenset("place spot again also both each so very".split()))


def _names_a_motion(quote: str) -> bool:
    """Whether a quote holds a word that may name a motion (not only articles, numbers, units,
    ways, speeds or the subject)."""
    return any(w not in _NOT_MOTION and number_value(w) is None for w in re.findall(r"[\w'/°-]+", quote.lower()))


def _kind_of(do: object) -> str:
    """The kind of motion a `do` names: a step repeating the words of the one before with a
    motion of the same kind ("waves": a right-hand wave, then a left-hand one) is the model
    choosing twice, not the story telling two motions."""
    if do in FORWARD_GAITS:
        return "gait"
    return str(do) if do in ("turn", "stand", "other") else "gesture"


def _within(inner: tuple[int, int], outer: tuple[int, int]) -> bool:
    return outer[0] <= inner[0] and inner[1] <= outer[1]


_SENTENCE_STOP = re.compile(r"[.!?;]")


def _clause(story: str, span: tuple[int, int], nxt: tuple[int, int] | None) -> str:
    """A step's words from its quote's start to the next step's quote (if later), within its sentence."""
    end = len(story)
    stop = _SENTENCE_STOP.search(story, span[1])
    if stop is not None:
        end = stop.start()
    if nxt is not None and span[1] <= nxt[0] < end:
        end = nxt[0]
    return story[span[0]:max(end, span[1])].strip(" ,")


def _way(raw: object, where: str) -> str | None:
    """The way a story's word says (forward, backward, left, right, back, around); None for none."""
    if raw in (None, "none"):
        return None
    way = _WAYS.get(str(raw).lower())
    if way is None:
        raise AnswerError(f"{where}.way '{raw}' is not a word of a way")
    return way


def _quote_text(raw: object) -> str | None:
    if isinstance(raw, list):
        return " ".join(str(w) for w in raw)
    return raw if isinstance(raw, str) else None


def _phrase(words: str) -> str:
    """An `other` motion's words without the subject before its verb ("a person jumps" -> "jumps")."""
    tokens = words.split()
    while len(tokens) > 1 and tokens[0].lower() in _SUBJECT:
        tokens = tokens[1:]
    return " ".join(tokens)
