"""Story text -> Steps: every sentence parsed once and read by the grammar of motion.

The sentences are parsed in one batch (spaCy, language_model.py, loaded on the first plan),
the scene's place names, and the story's misspellings of them, parsed as one plain noun
(parsed_text.py), and read by the grammar of motion from their dependency parse
(motion_language.py). Which sentences and verbs name a place is read from the parse (a place
noun, "there", "home", a to-phrase), and so are the verbs of those words: a walk to places (the
place noun that "to" / "towards" / "into" / "onto" governs, legs "then to B" and "back to C",
"backwards", "there", "around the fountain"), a gesture at a place (at / by / in front of ...,
said before or after the verb, "there"), a wait at one. Anything else such words say goes to
the place parser (rules.py; see there). A sentence that goes from place to place and says
nothing only the grammar reads (no turn, direction or "while") is read verb by verb, from the
parse alone (MotionGrammar.sentence_steps' `by_verb`). Each Step keeps the characters of the
story it came from (Step.span -> Segment.story_span).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from services.scheduler.domain import clauses
from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.clauses import Clause
from services.scheduler.domain.errors import UnknownLocation
from services.scheduler.domain.gestures import gesture
from services.scheduler.domain.language_model import LanguageModel
from services.scheduler.domain.lexicon import speed_factor, style_of
from services.scheduler.domain.locations import LocationIndex, LocationMatch
from services.scheduler.domain.motion_grammar import STANDING_WAITS
from services.scheduler.domain.motion_language import MotionGrammar, MotionLimits
from services.scheduler.domain.parsed_text import PLACE_NOUN, ParsedText, prepare_many
from services.scheduler.domain.quantities import stated_duration
from services.scheduler.domain.rules import ParseResult, RulesParser
from services.scheduler.domain.spelling import NOT_PLACES, destination_phrases, near_match
from services.scheduler.domain.steps import Step
from services.scheduler.domain.verb_phrases import VerbPhrase
from services.scheduler.domain.verbs import KNOWN_FORMS, RAISE_FORMS

if TYPE_CHECKING:
    from spacy.tokens import Token

_SENTENCE_END = re.compile(r"[!?;\n]+|\.(?!\d)")  # clauses._SENTENCE

def read_story(story: str, index: LocationIndex, language: LanguageModel, limits: MotionLimits,
               open_forms: Mapping[str, str] | None = None) -> ParseResult:
    """The story's Steps in order and the warnings met reading it."""
    rules = RulesParser(index, limits.max_step_s, open_forms)
    rules.begin(story)
    index = index.with_aliases(rules.misspellings)  # "walks to the fountian": the fountain, warned once
    grammar = MotionGrammar(limits, open_forms, protagonist(story))
    steps: list[Step] = []
    warnings: list[str] = []
    spans = _sentence_spans(story)
    # a sentence going from place to place, unless it also says what only the grammar reads
    # ("walks to the pond, turns around and waves", "walks to the stage while waving")
    prepared = prepare_many([story[lo:hi] for lo, hi in spans], language.parse_many, index.char_spans)
    placed = [_names_place(p.doc, p, index) and not _grammar_words(story[lo:hi])
              for p, (lo, hi) in zip(prepared, spans, strict=True)]
    docs = iter(prepared)

    def place_of(words: str, verb: VerbPhrase, parsed: ParsedText) -> list[Step] | None:
        """The Steps of a verb's words that name a place (None when they name none): a walk to
        places or a gesture at one read from the parse, else the rules' reading; several steps
        with the spans of their own words in `words` ("walks to the well, then to the gazebo")."""
        tokens = _tokens_of(words, verb, parsed)
        if not _names_place(tokens, parsed, index):
            return None
        if open_forms is None and not _spotted(words, index, open_forms):
            # "She looks at the statue": no motion, but "walks there" means the statue
            named = [hit.name for t in tokens if t.lower_ == PLACE_NOUN
                     and (hit := index.match(parsed.story[slice(*parsed.span(t.idx, t.idx + len(t)))])) is not None
                     and hit.warning is None]
            if named:
                rules.remember(named[-1])
            return []
        vw = _verb_words(words, verb, parsed, index, rules, open_forms)
        got = None if vw is None else (_walk_to(vw, verb, index, rules.last_place, limits.max_step_s)
                                        or _action_at(vw, verb, rules.last_place, limits.max_step_s)
                                        or _stand_at(vw, limits.max_step_s))
        if got is not None:
            if vw is not None and vw.places:
                rules.remember(vw.places[-1][1])
        else:
            got = rules.sentence_steps(words)
        return got if len(got) < 2 else _parts(got, words)

    for (lo, hi), place in zip(spans, placed, strict=True):
        text = story[lo:hi]
        parsed = next(docs)
        for sent in parsed.doc.sents:  # type: ignore[attr-defined]
            a, b = parsed.span(sent.start_char, sent.end_char)
            if not text[a:b].strip() or (not place and grammar.about_someone_else(sent)):
                continue  # "The crowd cheers.": not the character's
            got, notes = grammar.sentence_steps(sent, parsed, limits.max_step_s, placed=place_of,
                                                by_verb=place)
            steps += [replace(st, span=None if st.span is None else (st.span[0] + lo, st.span[1] + lo))
                      for st in got]
            warnings += notes
    return ParseResult(steps, rules.warnings + warnings)


# prepositions that make the place noun they govern a walk's destination
_TO = frozenset({"to", "towards", "toward", "into", "onto"})
# a walk to a place said with one of these is walked backwards ("walks backwards to the bench")
_BACKWARDS = frozenset({"backwards", "backward"})
_FAREWELL_VERBS = frozenset({"say", "says", "said", "saying", "wave", "waves", "waved", "waving"})
_SHOW_FORMS = frozenset({"show", "shows", "showed", "showing"})
_NOT_PLACES = frozenset(NOT_PLACES) | lx.START_WORDS


def _names_place(tokens: Iterable[Token], parsed: ParsedText, index: LocationIndex) -> bool:
    """Whether the parse's tokens name a place: a scene place's noun, "there" / "home" (the place
    named before, the start), or what a to-phrase goes to ("walks to it", "to the libary")."""
    for t in tokens:
        if t.lower_ in ("there", "home") or (t.lower_ in ("it", "them", "that") and t.head.lower_ in _TO):
            return True
        after = t.doc[t.i + 1:t.i + 3]
        if t.lower_ in _TO and len(after) == 2 and after[0].lower_ in lx.DETERMINERS and \
                after[1].lower_ not in _NOT_PLACES and after[1].lower_ not in index.scene_words:
            return True  # a destination, named or not ("to the libary"), but no side nor the scene
        if t.lower_ == PLACE_NOUN and index.match(parsed.story[slice(*parsed.span(t.idx, t.idx + len(t)))]):
            return True
    return False


def _tokens_of(words: str, verb: VerbPhrase, parsed: ParsedText) -> list[Token]:
    """The parse's tokens of the verb's words (`words`: the story's words around the verb)."""
    at, _ = parsed.span(verb.token.idx, verb.token.idx + len(verb.token))
    start = parsed.story.rfind(words, 0, at + len(words))  # the words that hold the verb
    end = start + len(words)
    return [t for t in parsed.doc if start <= parsed.span(t.idx, t.idx + len(t))[0]
            and parsed.span(t.idx, t.idx + len(t))[1] <= end]


@dataclass
class _VerbWords:
    """One verb's words as the place parser cuts them (their connectives left out: "Finally he
    walks", "Proudly, he walks" are one clause), its form in the story and the places its parse names."""

    form: str
    cut: list[Clause]  # its clauses as the place parser cuts them
    tokens: list[str]
    unnamed: list[str]  # the tokens besides the place names: no verb or style in "the punching bag"
    places: list[tuple[Token, str]]  # (place noun of the parse, canonical name)


def _verb_words(words: str, verb: VerbPhrase, parsed: ParsedText, index: LocationIndex, rules: RulesParser,
                open_forms: Mapping[str, str] | None) -> _VerbWords | None:
    """The verb's words when they are its alone (no other verb the place parser knows), else
    None; a misspelt place name in them reads as the name (the index has it as an alias)."""
    tok = verb.token
    a, b = parsed.span(tok.idx, tok.idx + len(tok))
    form = parsed.story[a:b].lower()
    cut = clauses.split(clauses.normalise(words))
    for c in cut:
        c.tokens = rules.corrected(c.tokens)
    tokens = [w for c in cut for w in c.tokens]
    unnamed = clauses.tokens(clauses.normalise(index.without_names(words)))
    if _spotted(words, index, open_forms) != [form]:
        return None
    places = []
    for t in verb.own:
        if t.lower_ == PLACE_NOUN:
            s, e = parsed.span(t.idx, t.idx + len(t))
            hit = index.match(parsed.story[s:e])
            if hit is not None and hit.warning is None:
                places.append((t, hit.name))
    return _VerbWords(form, cut, tokens, unnamed, places)


def _spotted(words: str, index: LocationIndex, open_forms: Mapping[str, str] | None) -> list[str]:
    """The forms in `words` of the verbs the place parser knows, in order, place names left out:
    "the steps", "after the dance" are nouns ("to the cafe, bow" is a verb); "says goodbye" one verb."""
    marked = clauses.tokens(clauses.normalise(_names_marked(words, index)))
    return [w for k, w in enumerate(marked)
            if (w in KNOWN_FORMS or w in RAISE_FORMS or w in (open_forms or ())) and w not in lx.NOT_VERBS
            and not (k > 0 and marked[k - 1] in ("the", "these", "those"))
            and not (w in lx.FAREWELLS and k > 0 and marked[k - 1] in _FAREWELL_VERBS)]


def _names_marked(text: str, index: LocationIndex) -> str:
    """`text` with each location name it says replaced by one word that is no verb."""
    for a, b in reversed(index.char_spans(text)):
        text = text[:a] + "named_place" + text[b:]
    return text


def _walk_to(vw: _VerbWords, verb: VerbPhrase, index: LocationIndex, last_place: str | None,
             max_s: float) -> list[Step] | None:
    """A locomotion verb whose words go to scene places, each the object of "to" / "towards" /
    "into" / "onto" ("she walks slowly to the bench", "walks to the well, then to the gazebo"),
    read from the parse: each place noun's story words are a leg's destination, the first leg's
    preposition hung on the verb; "walks there" goes to the place named before, "walks around
    the fountain" there and then around it. None for any other verb's words."""
    if vw.form not in mg.LOCOMOTION_FORMS:
        return None
    tok = verb.token
    after = vw.tokens[vw.tokens.index(vw.form) + 1:] if vw.form in vw.tokens else []
    if not vw.places:  # "walks there", "runs back to it", "walks home"
        if len(vw.cut) != 1:
            return None
        if ("there" in after or lx.pronoun_destination(after)) and last_place is not None:
            return [_leg(vw, vw.tokens, last_place, index, max_s)]
        if lx.says_start(after):
            return [replace(_leg(vw, vw.tokens, None, index, max_s), back=False, to_start=True)]
        for words in destination_phrases(after, index):  # "walks to the libary": no such place
            if near_match(words, index) is None:
                phrase = " ".join(words)
                raise UnknownLocation(phrase, index.names, index.nearest(phrase))
        return None
    if len(vw.places) == 1 and len(vw.cut) == 1 and vw.places[0][0].head.lower_ in ("around", "round") \
            and vw.places[0][0].head.head.i == tok.i and _BACKWARDS.isdisjoint(after) and "there" not in after:
        there = _leg(vw, vw.tokens, vw.places[0][1], index, max_s)  # "walks around the fountain (for 10 s)"
        return [replace(there, duration_s=None), replace(there, kind="wander")]
    for k, (noun, _) in enumerate(vw.places):
        prep = noun.head
        # "walks back to the gate", "walks slowly backwards to the gate"
        on = prep.head.head if prep.head.lower_ == "back" or prep.head.lower_ in _BACKWARDS else prep.head
        if k == 0 and noun.dep_ == "dobj" and prep.i == tok.i and vw.form in lx.DEST_PREPS:
            continue  # "approaches the fountain", "reaches the gate": the verb goes there
        if noun.dep_ != "pobj" or prep.lower_ not in _TO or noun.i < tok.i or (k == 0 and on.i != tok.i):
            return None
    legs = _legs(vw)
    if legs is not None and len(legs) == len(vw.places) + 1 and legs[-1][:2] == [vw.form, "back"] \
            and not index.char_spans(" ".join(legs[-1])):
        legs, way_back = legs[:-1], legs[-1]  # "walks to the gate and then back": back where it came from
    else:
        way_back = None
    if legs is None or len(legs) != len(vw.places):
        return None
    steps = []
    named: list[tuple[list[str], str | None]] = [*zip(legs, [n for _, n in vw.places], strict=True)]
    for leg, name in named + ([(way_back, None)] if way_back else []):
        text = " ".join(leg)
        if name is not None and [index.match(text[a:b]) for a, b in index.char_spans(text)] != \
                [LocationMatch(name, None)]:
            return None  # each leg names its own place, once
        steps.append(_leg(vw, leg, name, index, max_s))
    return steps


def _leg(vw: _VerbWords, leg: list[str], name: str | None, index: LocationIndex, max_s: float) -> Step:
    """One leg of a walk: to place `name` (None: back where it came from), from its tokens."""
    walked, factor = mg.LOCOMOTION_VERBS[mg.LOCOMOTION_FORMS[vw.form]]
    action = "walk-back" if not _BACKWARDS.isdisjoint(leg[leg.index(vw.form) + 1:] if vw.form in leg else leg) \
        else walked
    text = " ".join(leg)
    duration, _ = stated_duration(leg, max_s)
    return Step("locomotion", action, style_of(" ".join(clauses.tokens(index.without_names(text)))),
                name, duration, factor * speed_factor(leg), back=name is None, source=text)


def _legs(vw: _VerbWords) -> list[list[str]] | None:
    """The tokens of each leg of a walk as the place parser glues its clauses: a clause going on
    from the walk ("then to the gazebo") is a leg said with the walk's verb, a verbless clause
    ("slowly") joins the leg before it, or after a sequence word the leg after it; "then back (to the
    gate)" is a leg, "walks to the gate and walks to the pond" two."""
    legs: list[list[str]] = []
    pending: list[str] = []
    for c in vw.cut:
        if vw.form in c.tokens or c.tokens[0] in clauses.CONTINUES_MOVE:
            legs.append(pending + (c.tokens if vw.form in c.tokens else [vw.form, *c.tokens]))
            pending = []
        elif legs and c.conn not in clauses.SEQUENCE:
            legs[-1] += c.tokens
        else:
            pending += c.tokens
    if pending and legs:
        legs[-1] += pending
    return legs if legs and vw.form in legs[0] else None


def _stand_at(vw: _VerbWords, max_s: float) -> list[Step] | None:
    """A standing wait ("waits at the bus stop for a minute", "stands there"): standing, at the
    place that "at" / "by" / ... governs; "there" is no place of its own here (it stands where it
    is). None for any other verb's words."""
    if vw.form not in mg.IDLE_FORMS or mg.IDLE_FORMS[vw.form] not in STANDING_WAITS or len(vw.places) > 1 \
            or len(vw.cut) > 1:
        return None
    place = None
    if vw.places:
        (noun, name), = vw.places
        if noun.dep_ != "pobj" or _place_prep(noun) not in lx.ACTION_PLACE_PREPS:
            return None
        place = name
    duration, _ = stated_duration(vw.tokens, max_s)
    return [Step("stand", "stand", style_of(" ".join(vw.unnamed)), place, duration, source=" ".join(vw.tokens))]


def _place_prep(noun: Token) -> str:
    """The preposition of a place noun as the lexicon names it: "at", "in_front_of", "next_to"."""
    head = noun.head
    if head.lower_ == "of" and head.head.lower_ == "front" and head.head.head.lower_ == "in":
        return "in_front_of"
    if head.lower_ == "to" and head.head.lower_ == "next":
        return "next_to"
    return head.lower_


def _action_at(vw: _VerbWords, verb: VerbPhrase, last_place: str | None, max_s: float) -> list[Step] | None:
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
            any(c.tokens[0] in clauses.CONTINUES_MOVE for c in vw.cut if vw.form not in c.tokens):
        return None  # "waves, then to the gate": a leg (the rules' reading)
    place: str | None = None
    if vw.places:
        (noun, name), = vw.places
        head = noun.head
        if any(t.dep_ != "det" for t in noun.doc[head.i + 1:noun.i]):
            return None
        at = _place_prep(noun)
        if noun.i < verb.token.i and not (at in lx.ACTION_PLACE_PREPS and (verb.token in head.ancestors
                                                                      or head in verb.token.ancestors)):
            return None  # "At the fountain, he dances": the place said first, on the verb (or it on the place)
        if noun.dep_ == "pobj" and at in lx.ACTION_PLACE_PREPS:
            place = name
        elif noun.dep_ != "pobj" and not (noun.dep_ == "dobj" and head.i == verb.token.i):
            return None  # "says goodbye to the statue": at no place
    if place is None and "there" in after:
        place = last_place  # "dances there": the place named before this verb
    duration, reps = stated_duration(vw.tokens, max_s)
    each = None if duration is None else duration / reps  # "kicks twice for 4 s": the time shared out
    act = gesture(lemma, after, duration)
    return [Step("action", act, style_of(" ".join(vw.unnamed)), place, each, source=" ".join(vw.tokens))
            for _ in range(reps)]


# the words only the grammar reads (a sentence with one is read as every other one): turning
# verbs in every form, directions and simultaneity
_GRAMMAR_WORDS = (frozenset(mg.TURN_FORMS) | mg.FORWARD_WORDS | mg.BACKWARD_WORDS | mg.SIDE_WORDS
                  | mg.DIAGONAL_WORDS | mg.CLOCKWISE_WORDS | mg.COUNTER_WORDS | mg.SIMULTANEOUS_ADVERBS
                  | (mg.WHILE_MARKS - {"as"}))
_LETTERS = re.compile(r"[a-z]+")
_SAME_TIME = re.compile(r"\bat the same time\b", re.IGNORECASE)


def _grammar_words(sentence: str) -> bool:
    """Whether a sentence says what the rules do not read: a simultaneity, a turn, a direction."""
    words = _LETTERS.findall(sentence.lower())  # "u-turn", "counter-clockwise": their parts
    return not _GRAMMAR_WORDS.isdisjoint(words) or _SAME_TIME.search(sentence) is not None


_WORD = re.compile(r"[a-z-]+")  # a word of the story before any parse


def protagonist(story: str) -> str | None:
    """The noun a story opens with as its character, "The (young) fighter walks ..." -> 'fighter'
    (the word before the first verb the rules know, within a few words of the article), else None:
    later sentences about "the fighter" are the character's."""
    words = _WORD.findall(story[:80].lower())
    if not words or words[0] not in ("the", "a", "an"):
        return None
    for i in range(1, min(len(words) - 1, 5)):
        if words[i + 1] in KNOWN_FORMS:
            return words[i]
    return None


def _sentence_spans(story: str) -> list[tuple[int, int]]:
    """[start, end) of each sentence, cut as the rules parser cuts them (clauses.sentences)."""
    spans, last = [], 0
    for m in _SENTENCE_END.finditer(story):
        if story[last:m.start()].strip():
            spans.append((last, m.end()))
        last = m.end()
    if story[last:].strip():
        spans.append((last, len(story)))
    return spans


def _parts(steps: list[Step], words: str) -> list[Step]:
    """Steps read from one verb's `words`, each with the span of its own words there: its first
    word found after the step before (else its second: the verb the rules put before a
    verbless "then to the gazebo"), to its last; the whole of `words` where not found."""
    low = words.lower()
    cursor = 0
    out = []
    for step in steps:
        said = [w.replace("_", " ") for w in (step.source or "").split()]
        a = next((i for i in (low.find(w, cursor) for w in said[:2]) if i >= 0), -1)
        b = low.find(said[-1], a) if a >= 0 else -1
        if b < 0:
            out.append(replace(step, span=(0, len(words))))
            continue
        out.append(replace(step, span=(a, b + len(said[-1]))))
        cursor = b + len(said[-1])
    return out
