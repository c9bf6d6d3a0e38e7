"""The words of one verb that name scene places, read from the parse as Steps: a walk to
places and its legs ("walks to the well, then to the gazebo", "and back", "there", "around the
fountain", "home", "to it"), a vague move that goes nowhere it says, a gesture at a place (at /
by / in front of ..., said before or after the verb, "there"), a standing wait or an idle verb
at one, an open verb with captions; several verbs in one verb's words are read verb by verb.

A verb's words are the parse's tokens as the story says them (a place name is one noun of the
parse, parsed_text.py), parted at the connectives motion_grammar declares; each Step's source
is the story's own words from its first word to its last. A reader returns None for words it
does not know; none knowing them, the grammar reads the verb (motion_language.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import UnknownLocation
from services.scheduler.domain.gestures import gesture, sidestep, turn
from services.scheduler.domain.lexicon import speed_factor, style_of
from services.scheduler.domain.locations import LocationIndex, LocationMatch
from services.scheduler.domain.motion_grammar import RAISE_FORMS, STANDING_WAITS, VAGUE_MOVES
from services.scheduler.domain.open_vocabulary import OPEN, open_phrase, unknown_verb
from services.scheduler.domain.parsed_text import PLACE_NOUN, ParsedText
from services.scheduler.domain.quantities import distance_m, stated_duration
from services.scheduler.domain.spelling import destination_phrases, near_match
from services.scheduler.domain.steps import Step

if TYPE_CHECKING:
    from spacy.tokens import Token

    from services.scheduler.domain.verb_phrases import VerbPhrase

# prepositions that make the place noun they govern a walk's destination
TO = frozenset({"to", "towards", "toward", "into", "onto"})
# a walk to a place said with one of these is walked backwards ("walks backwards to the bench")
_BACKWARDS = frozenset({"backwards", "backward"})
_FAREWELL_VERBS = frozenset({"say", "says", "said", "saying", "wave", "waves", "waved", "waving"})
_SHOW_FORMS = frozenset({"show", "shows", "showed", "showing"})


@dataclass(frozen=True)
class Word:
    """A word of the parse as the story says it (lower case), with its [start, end) in the story;
    a scene place's name is one word of the parse ("old bench")."""

    text: str
    start: int
    end: int
    place: bool
    token: Token = field(compare=False, repr=False)


def words_of(tokens: list[Token], parsed: ParsedText) -> list[Word]:
    """The words of the parse's tokens, commas kept (they part a verb's words), other punctuation left out."""
    out = []
    for t in tokens:
        if t.is_space or (t.is_punct and t.lower_ != ","):
            continue
        a, b = parsed.span(t.idx, t.idx + len(t))
        if a < b:  # not a word of the parse's own ("he" for "a person" is the person's)
            out.append(Word(parsed.story[a:b].lower().replace("\u2019", "'"), a, b, t.lower_ == PLACE_NOUN, t))
    return out


def _texts(words: list[Word]) -> list[str]:
    """The words as lower-case strings, a place name's each on its own."""
    return [w for x in words for w in x.text.split()]


def _said(words: list[Word], story: str) -> str:
    """The story's text from the first of `words` to the last."""
    return story[words[0].start:words[-1].end] if words else ""


@dataclass
class _Part:
    """The words of a verb's words between two connectives ("then", ",", "and", "after that")."""

    conn: str  # the connective before it; "" at the start
    words: list[Word]

    @property
    def said(self) -> list[str]:
        return _texts(self.words)


def _connective(texts: list[str], k: int) -> int:
    """How many of the words from k make a connective (0: none): "next to", "a while", "and a half" are none."""
    for c in mg.PART_CONNECTIVES:
        if tuple(texts[k:k + len(c)]) != c:
            continue
        if (c == ("next",) and texts[k + 1:k + 2] == ["to"]) \
                or (c == ("and",) and texts[k + 1:k + 3] == ["a", "half"]) \
                or (c == ("while",) and k > 0 and texts[k - 1] in ("a", "little", "short", "long")):
            return 0
        return len(c)
    return 0


def _parts_of(words: list[Word]) -> list[_Part]:
    """The verb's words parted at their connectives, each part with the connective before it (a
    comma after a sequence word does not replace it)."""
    texts = [w.text for w in words]
    parts: list[_Part] = []
    conn, now, k = "", [], 0
    while k < len(words):
        n = _connective(texts, k)
        if n == 0:
            now.append(words[k])
            k += 1
            continue
        if now:
            parts.append(_Part(conn, now))
            conn, now = "", []
        said = " ".join(texts[k:k + n])
        conn = said if said != "," or conn not in mg.SEQUENCE_CONNECTIVES else conn
        k += n
    if now:
        parts.append(_Part(conn, now))
    return parts


@dataclass
class VerbWords:
    """One verb's words parted at their connectives ("Finally he walks", "Proudly, he walks" are
    one part), its form in the story and the places its parse names."""

    form: str
    token: Token  # the verb in the parse
    parts: list[_Part]
    words: list[Word]  # connectives too
    places: list[tuple[Token, str]]  # (place noun of the parse, canonical name)
    story: str
    goes_on: bool = False  # a part that goes on with the walk before another verb: `form` is the walk's

    @property
    def tokens(self) -> list[str]:
        """The words of its parts (no connectives), a place name's each on its own."""
        return [w for p in self.parts for w in p.said]

    @property
    def mask(self) -> list[bool]:
        """Per word of `tokens`: whether it is part of a place name."""
        return [w.place for p in self.parts for w in p.words for _ in w.text.split()]

    @property
    def unnamed(self) -> list[str]:
        """The words besides the place names: no verb or style in "the punching bag"."""
        return [w.text for w in self.words if not w.place and w.text != ","]

    @property
    def text(self) -> str:
        """The story's text of its parts (the connectives around them left out)."""
        return _said([w for p in self.parts for w in p.words], self.story)


def verb_words(said: list[Word], verb: VerbPhrase, parsed: ParsedText, index: LocationIndex,
                open_forms: Mapping[str, str] | None) -> VerbWords | None:
    """The verb's words when they are its alone (no other verb of the lexicon in them), else None."""
    tok = verb.token
    form = parsed.said(tok).lower()
    found = spotted(said, open_forms)
    if found != [form] and (open_forms is None or found):  # with captions a verb the lexicon does not know
        return None
    places = [(t, name) for t in verb.own if (name := scene_place(t, parsed, index)) is not None]
    return VerbWords(form, tok, _parts_of(said), said, places, parsed.story)


def scene_place(t: Token, parsed: ParsedText, index: LocationIndex) -> str | None:
    """The scene place a place noun of the parse names, said right (no misspelling warned of), else None."""
    if t.lower_ != PLACE_NOUN:
        return None
    hit = index.match(parsed.said(t))
    return hit.name if hit is not None and hit.warning is None else None


def verb_groups(said: list[Word], story: str, index: LocationIndex,
                 open_forms: Mapping[str, str] | None) -> list[VerbWords] | None:
    """The words of each verb the lexicon knows in words that say several ("Run to the cafe,
    bow", "stands there for 7 seconds, then goes back to the playground"): a part with one verb
    starts its words, a verbless part joins the verb before it ("then to the pond" is a leg of
    its walk), or after a sequence word the verb after it. None where a part says two verbs."""
    groups: list[tuple[str, list[_Part]]] = []  # (the verb's form, "" for a part going on with a walk; parts)
    pending: list[_Part] = []
    walked = "walks"  # the walk a part going on goes on with
    for p in _parts_of(said):
        forms = spotted(p.words, open_forms)
        if len(forms) > 1:
            return None
        if forms:
            groups.append((forms[0], pending + [p]))
            pending = []
            walked = forms[0] if forms[0] in mg.LOCOMOTION_FORMS else walked
        elif groups and p.said[0] in mg.CONTINUES_MOVE and groups[-1][0] not in mg.LOCOMOTION_FORMS \
                and any(w.place for w in p.words):
            groups.append(("", [p]))  # "waves at the bench, then to the gate": a walk there
        elif groups and (p.conn not in mg.SEQUENCE_CONNECTIVES or p.said[0] in mg.CONTINUES_MOVE):
            groups[-1][1].append(p)
        else:
            pending.append(p)
    if not groups:
        return None
    groups[-1][1].extend(pending)
    out = []
    for form, g in groups:
        words = [w for p in g for w in p.words]
        token = next((w.token for w in words if w.text == form), words[0].token)
        places = [(w.token, hit.name) for w in words
                  if w.place and (hit := index.match(w.text)) is not None and hit.warning is None]
        out.append(VerbWords(form or walked, token, g, words, places, story, goes_on=not form))
    return out


def spotted(said: list[Word], open_forms: Mapping[str, str] | None) -> list[str]:
    """The forms in the words of the verbs the lexicon knows, in order, place names left out:
    "the steps", "after the dance" are nouns ("to the cafe, bow" is a verb); "says goodbye" one verb."""
    words = [w for w in said if w.text != ","]
    return [w.text for k, w in enumerate(words)
            if not w.place and (w.text in mg.VERB_FORMS or w.text in RAISE_FORMS or w.text in (open_forms or ()))
            and w.text not in lx.NOT_VERBS and not _noun(w.token)
            and not (w.text in lx.FAREWELLS and k > 0 and words[k - 1].text in _FAREWELL_VERBS)]


def _noun(t: Token) -> bool:
    """A verb's form the parse reads as a noun with a definite determiner ("the steps", "after the dance")."""
    return t.pos_ != "VERB" and any(c.dep_ == "det" and c.lower_ in ("the", "these", "those") for c in t.children)


def read_all(groups: list[VerbWords], said: list[Word], index: LocationIndex, last_place: str | None,
              open_forms: Mapping[str, str] | None, max_s: float) -> tuple[list[Step], str | None] | None:
    """The Steps of each verb's words in `said` and the place named last, None when a reader
    knows none of one verb's words. Of several verbs, each step has the span of its own words."""
    got: list[Step] = []
    for g in groups:
        steps = _read(g, index, last_place, open_forms, max_s)
        if steps is None:
            return None
        if g.places:
            last_place = g.places[-1][1]
        if len(groups) > 1:
            lo, hi = g.words[0].start - said[0].start, g.words[-1].end - said[0].start
            steps = [replace(st, span=(lo, hi) if st.span is None else (lo + st.span[0], lo + st.span[1]))
                     for st in steps]
        got += steps
    return got, last_place


def _read(vw: VerbWords, index: LocationIndex, last_place: str | None, open_forms: Mapping[str, str] | None,
          max_s: float) -> list[Step] | None:
    """The Steps of one verb's words read by the first reader that knows them, None when none does."""
    if vw.goes_on:
        return _leg_on(vw, max_s)
    for got in (_walk_to(vw, index, last_place, max_s), _vague_move(vw, index, max_s),
                _action_at(vw, last_place, max_s), _stand_at(vw, max_s), _idle_at(vw, open_forms, max_s),
                _open_at(vw, last_place, open_forms, max_s)):
        if got is not None:
            return got
    return None


def _leg_on(vw: VerbWords, max_s: float) -> list[Step] | None:
    """A part that goes on with a walk after another verb ("waves at the bench, then to the
    gate"): a leg to its one place, walked as the walk before it (else walked)."""
    if len(vw.places) != 1 or vw.places[0][0].dep_ != "pobj" or vw.places[0][0].head.lower_ not in TO:
        return None
    return [_leg(vw, ([vw.form, *vw.tokens], vw.words), vw.places[0][1], max_s)]


def _walk_to(vw: VerbWords, index: LocationIndex, last_place: str | None,
             max_s: float) -> list[Step] | None:
    """A locomotion verb whose words go to scene places, each the object of "to" / "towards" /
    "into" / "onto" ("she walks slowly to the bench", "walks to the well, then to the gazebo"),
    read from the parse: each place noun's story words are a leg's destination, the first leg's
    preposition hung on the verb; "walks there" goes to the place named before, "walks around
    the fountain" there and then around it. None for any other verb's words."""
    if vw.form not in mg.LOCOMOTION_FORMS:
        return None
    tok = vw.token
    after = vw.tokens[vw.tokens.index(vw.form) + 1:] if vw.form in vw.tokens else []
    if not vw.places:  # "walks there", "runs back to it", "walks home"
        if len(vw.parts) != 1:
            return None
        whole = (vw.tokens, vw.parts[0].words)
        if ("there" in after or lx.pronoun_destination(after)) and last_place is not None:
            return [_leg(vw, whole, last_place, max_s)]
        if lx.says_start(after):
            return [replace(_leg(vw, whole, None, max_s), back=False, to_start=True)]
        if ("there" in after or lx.pronoun_destination(after)) and last_place is None \
                and not _BACKWARDS.isdisjoint(after) and sidestep(after) is None:
            # "walks backwards there" with no place named before: a step back
            return [replace(_leg(vw, whole, None, max_s), kind="shift", back=False, shift_m=distance_m(after) or 1.5)]
        _unknown_destinations(after, index)  # "walks to the libary": no such place
        return None
    if len(vw.places) == 1 and len(vw.parts) == 1 and vw.places[0][0].head.lower_ in ("around", "round") \
            and vw.places[0][0].head.head.i == tok.i and _BACKWARDS.isdisjoint(after) and "there" not in after:
        # "walks around the fountain (for 10 s)"
        there = _leg(vw, (vw.tokens, vw.parts[0].words), vw.places[0][1], max_s)
        return [replace(there, duration_s=None), replace(there, kind="wander")]
    for k, (noun, _) in enumerate(vw.places):
        if noun.dep_ == "compound" and noun.head.dep_ == "pobj" and noun.head.lower_ != PLACE_NOUN:
            noun = noun.head  # "to the oak tre": the place's name goes on
        prep = noun.head
        # "walks back to the gate", "walks slowly backwards to the gate"
        on = prep.head.head if prep.head.lower_ == "back" or prep.head.lower_ in _BACKWARDS else prep.head
        if on.lower_ == "way" and on.dep_ == "dobj":
            on = on.head  # "makes her way to the bench"
        if k == 0 and noun.dep_ == "dobj" and prep.i == tok.i and vw.form in lx.DEST_PREPS:
            continue  # "approaches the fountain", "reaches the gate": the verb goes there
        if noun.dep_ != "pobj" or prep.lower_ not in TO or noun.i < tok.i or (k == 0 and on.i != tok.i):
            return None
    legs = _legs(vw)
    for own, own_words in legs or ():
        if any(w.token.i == tok.i for w in own_words):  # the verb's own leg ("then to the libary" is no leg)
            _known_places(own[own.index(vw.form) + 1:], own_words, index)
    if legs is not None and len(legs) == len(vw.places) + 1 and legs[-1][0][:2] == [vw.form, "back"] \
            and not any(w.place for w in legs[-1][1]):
        legs, way_back = legs[:-1], legs[-1]  # "walks to the gate and then back": back where it came from
    else:
        way_back = None
    if legs is None or len(legs) != len(vw.places):
        return None
    steps = []
    named: list[tuple[_Leg, str | None]] = [*zip(legs, [n for _, n in vw.places], strict=True)]
    start = vw.words[0].start
    for leg, name in named + ([(way_back, None)] if way_back else []):
        if name is not None and [index.match(w.text) for w in leg[1] if w.place] != [LocationMatch(name, None)]:
            return None  # each leg names its own place, once
        step = _leg(vw, leg, name, max_s)
        said = leg[1]
        steps.append(step if len(named) + bool(way_back) < 2 else
                     replace(step, span=(said[0].start - start, said[-1].end - start)))
    return steps


# a leg of a walk: its words as strings (the walk's verb first where the leg goes on without
# it: "then to the gazebo"), and the story's words it is said in
_Leg = tuple[list[str], list[Word]]


def _known_places(after: list[str], words: list[Word], index: LocationIndex) -> None:
    """UnknownLocation for a leg that goes to a place that is no scene place, nor close to one
    ("walks to the gaet, then to the pond"), naming the nearest."""
    if any(w.place for w in words) or "there" in after or lx.pronoun_destination(after) or lx.says_start(after):
        return
    _unknown_destinations(after, index)


def _unknown_destinations(after: list[str], index: LocationIndex) -> None:
    """UnknownLocation, naming the nearest, for the first destination phrase of `after` that is
    no scene place nor close to one."""
    for phrase in destination_phrases(after, index):
        if near_match(phrase, index) is None:
            said = " ".join(phrase)
            raise UnknownLocation(said, index.names, index.nearest(said))


def _leg(vw: VerbWords, leg: _Leg, name: str | None, max_s: float) -> Step:
    """One leg of a walk: to place `name` (None: back where it came from), from its words."""
    said, words = leg
    walked, factor = mg.LOCOMOTION_VERBS[mg.LOCOMOTION_FORMS[vw.form]]
    action = "walk-back" if not _BACKWARDS.isdisjoint(said[said.index(vw.form) + 1:] if vw.form in said else said) \
        else walked
    text = _said(words, vw.story)
    duration, _ = stated_duration([text], max_s)
    style = style_of(" ".join(w.text for w in words if not w.place and w.text != ","))
    return Step("locomotion", action, style, name, duration, factor * speed_factor(said), back=name is None,
                source=text)


def _legs(vw: VerbWords) -> list[_Leg] | None:
    """The words of each leg of a walk: a part going on from the walk ("then to the gazebo")
    is a leg said with the walk's verb, a verbless part ("slowly") joins the leg before it, or
    after a sequence word the leg after it; "then back (to the gate)" is a leg, "walks to the
    gate and walks to the pond" two."""
    legs: list[_Leg] = []
    pending: _Leg = ([], [])
    for p in vw.parts:
        said = p.said
        if vw.form in said or said[0] in mg.CONTINUES_MOVE:
            legs.append((pending[0] + (said if vw.form in said else [vw.form, *said]), pending[1] + p.words))
            pending = ([], [])
        elif legs and p.conn not in mg.SEQUENCE_CONNECTIVES:
            legs[-1] = (legs[-1][0] + said, legs[-1][1] + p.words)
        else:
            pending = (pending[0] + said, pending[1] + p.words)
    if pending[0] and legs:
        legs[-1] = (legs[-1][0] + pending[0], legs[-1][1] + pending[1])
    return legs if legs and vw.form in legs[0][0] else None


def _vague_move(vw: VerbWords, index: LocationIndex, max_s: float) -> list[Step] | None:
    """A vague move that goes to no place its words say ("the smell of bread comes from the
    market", "comes into the park from the gate", "a wind is moving through the leaves of the old
    trees"): no step of its own (the grammar reads the verb). None for any other verb's words."""
    lemma = mg.LOCOMOTION_FORMS.get(vw.form)
    if lemma not in VAGUE_MOVES or lemma in ("return", "back", "step", "sidestep") or vw.form not in vw.tokens:
        return None
    after = vw.tokens[vw.tokens.index(vw.form) + 1:]
    if not {"there", "back", "home", *_BACKWARDS}.isdisjoint(after) or lx.pronoun_destination(after) \
            or lx.says_start(after) or turn(after) or sidestep(after) or next(destination_phrases(after, index), None):
        return None
    for noun in (w.token for w in vw.words if w.place and w.token.i > vw.token.i):
        if noun.dep_ != "pobj" or noun.head.lower_ not in lx.NOT_DEST_PREPS or noun.head.lower_ in ("around", "round"):
            return None  # "comes to the fountain", "comes around the fountain"
    return [] if stated_duration([vw.text], max_s)[0] is None else None


def _idle_at(vw: VerbWords, open_forms: Mapping[str, str] | None, max_s: float) -> list[Step] | None:
    """An idle verb that is no standing wait ("sits for ten seconds at the bench", "sits on the
    sofa"), at the place that "at" / "on" / ... governs: without captions the time walked, as the
    paper does; with them an open action its words name ('sit'). None for any other verb's words."""
    lemma = mg.IDLE_FORMS.get(vw.form)
    if lemma is None or lemma in STANDING_WAITS or len(vw.places) > 1 or len(vw.parts) > 1 \
            or vw.form not in vw.tokens:
        return None
    place = _governed_place(vw)
    if vw.places and place is None:
        return None
    duration, reps = stated_duration([vw.text], max_s)
    style = style_of(" ".join(vw.unnamed))
    if open_forms is None:
        return [Step("wander", "walk", style, place, duration, fill=True, source=vw.text)]
    text = open_phrase(vw.tokens, vw.tokens.index(vw.form), len(vw.tokens), vw.mask, lemma)
    each = None if duration is None else duration / reps
    return [Step("action", OPEN, style, place, each, source=vw.text, text=text) for _ in range(reps)]


def _open_at(vw: VerbWords, last_place: str | None, open_forms: Mapping[str, str] | None,
             max_s: float) -> list[Step] | None:
    """With captions, a caption's verb or one the lexicon does not know ("falls to the ground",
    "juggles there"): an open action named by its words as a caption would say it ('fall'), at
    the place that "at" / "on" / ... governs, or "there". None for any other verb's words."""
    if open_forms is None or len(vw.parts) != 1 or len(vw.places) > 1 or vw.form not in vw.tokens:
        return None
    tokens, mask = vw.tokens, vw.mask
    if vw.form in open_forms:
        at, lemma = tokens.index(vw.form), open_forms[vw.form]
    else:
        found = unknown_verb(tokens, mask, mg.VERB_FORMS)
        if found is None or tokens[found] != vw.form:
            return None
        at, lemma = found, vw.form
    if any(t in lx.NEGATIONS for t in tokens[max(0, at - 3):at]):
        return None
    place = _governed_place(vw)
    if place is None and "there" in tokens[at + 1:]:
        place = last_place
    duration, reps = stated_duration([vw.text], max_s)
    each = None if duration is None else duration / reps
    text = open_phrase(tokens, at, len(tokens), mask, lemma)
    return [Step("action", OPEN, style_of(" ".join(vw.unnamed)), place, each, source=vw.text, text=text)
            for _ in range(reps)]


def _stand_at(vw: VerbWords, max_s: float) -> list[Step] | None:
    """A standing wait ("waits at the bus stop for a minute", "stands there"): standing, at the
    place that "at" / "by" / ... governs; "there" is no place of its own here (it stands where it
    is). None for any other verb's words."""
    if vw.form not in mg.IDLE_FORMS or mg.IDLE_FORMS[vw.form] not in STANDING_WAITS or len(vw.places) > 1 \
            or len(vw.parts) > 1:
        return None
    place = _governed_place(vw)
    if vw.places and place is None:
        return None
    duration, _ = stated_duration([vw.text], max_s)
    return [Step("stand", "stand", style_of(" ".join(vw.unnamed)), place, duration, source=vw.text)]


def _governed_place(vw: VerbWords) -> str | None:
    """The verb's one place where "at" / "on" / "by" / ... governs its noun, else None."""
    if len(vw.places) != 1:
        return None
    (noun, name), = vw.places
    return name if noun.dep_ == "pobj" and _place_prep(noun) in lx.ACTION_PLACE_PREPS else None


def _place_prep(noun: Token) -> str:
    """The preposition of a place noun as the lexicon names it: "at", "in_front_of", "next_to"."""
    head = noun.head
    if head.lower_ == "of" and head.head.lower_ == "front" and head.head.head.lower_ == "in":
        return "in_front_of"
    if head.lower_ == "to" and head.head.lower_ == "next":
        return "next_to"
    return head.lower_


def _action_at(vw: VerbWords, last_place: str | None, max_s: float) -> list[Step] | None:
    """A gesture at a scene place ("kicks twice at the bench", "dances for ten seconds by the
    pond", "dances there": the place named before), read from the parse: the place noun that
    "at" / "by" / "on" / ... governs right before it. A gesture whose words name a place
    otherwise ("kicks the tree", "calls out to a friend") is at none. None for any other verb's
    words."""
    if vw.form not in vw.tokens:
        return None
    after = vw.tokens[vw.tokens.index(vw.form) + 1:]
    raised = vw.form in RAISE_FORMS and "up" in after[:5]  # "throws both arms up"
    if (vw.form not in mg.GESTURE_FORMS and not raised) or (vw.form in RAISE_FORMS and not raised) \
            or vw.form in _SHOW_FORMS:
        return None
    lemma = "raise" if raised else mg.GESTURE_FORMS[vw.form]
    if (lemma == "say" and lx.FAREWELLS.isdisjoint(after[:3])) or lemma in ("goodbye", "farewell") \
            or len(vw.places) > 1 or \
            any(p.said[0] in mg.CONTINUES_MOVE for p in vw.parts if vw.form not in p.said):
        return None  # "waves, then to the gate": a leg (the rules' reading)
    place: str | None = None
    if vw.places:
        (noun, name), = vw.places
        head = noun.head
        if any(t.dep_ != "det" for t in noun.doc[head.i + 1:noun.i]):
            return None
        at = _place_prep(noun)
        if noun.i < vw.token.i and not (at in lx.ACTION_PLACE_PREPS and (vw.token in head.ancestors
                                                                      or head in vw.token.ancestors)):
            return None  # "At the fountain, he dances": the place said first, on the verb (or it on the place)
        if noun.dep_ == "pobj" and at in lx.ACTION_PLACE_PREPS:
            place = name
        elif noun.dep_ != "pobj" and not (noun.dep_ == "dobj" and head.i == vw.token.i):
            return None  # "says goodbye to the statue": at no place
    if place is None and "there" in after:
        place = last_place  # "dances there": the place named before this verb
    duration, reps = stated_duration([vw.text], max_s)
    each = None if duration is None else duration / reps  # "kicks twice for 4 s": the time shared out
    act = gesture(lemma, after, duration)
    return [Step("action", act, style_of(" ".join(vw.unnamed)), place, each, source=vw.text)
            for _ in range(reps)]
