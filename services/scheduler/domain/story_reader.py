"""Story text -> Steps: every sentence parsed once and read by the grammar of motion.

The story's misspelt destinations are found once (spelling.py); the sentences are parsed in
one batch (spaCy, language_model.py, loaded on the first plan), the scene's place names, and
the story's misspellings of them, parsed as one plain noun (parsed_text.py), and read by the
grammar of motion from their dependency parse (motion_language.py). Which sentences and verbs
name a place is read from the parse (a place noun, "there", "home", a to-phrase); the words of
those verbs are read by the place readers (place_words.py), words no reader knows by the
grammar as every other verb's. A sentence that goes from place to place and says nothing only
the grammar reads (no turn, direction or "while") is read verb by verb, from the parse alone
(MotionGrammar.sentence_steps' `by_verb`). Each Step keeps the characters of the story it
came from (Step.span -> Segment.story_span).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.language_model import LanguageModel
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_grammar import RAISE_FORMS
from services.scheduler.domain.motion_language import MotionGrammar, MotionLimits
from services.scheduler.domain.parsed_text import PLACE_NOUN, ParsedText, prepare_many
from services.scheduler.domain.place_words import (
    TO,
    read_all,
    scene_place,
    spotted,
    verb_groups,
    verb_words,
    words_of,
)
from services.scheduler.domain.spelling import NOT_PLACES, parsed_misspellings
from services.scheduler.domain.steps import Step
from services.scheduler.domain.verb_phrases import VerbPhrase

if TYPE_CHECKING:
    from spacy.tokens import Token

_SENTENCE_END = re.compile(r"[!?;\n]+|\.(?!\d)")  # where the story is cut into sentences before the parse


@dataclass
class ParseResult:
    steps: list[Step]
    warnings: list[str]


def read_story(story: str, index: LocationIndex, language: LanguageModel, limits: MotionLimits,
               open_forms: Mapping[str, str] | None = None) -> ParseResult:
    """The story's Steps in order and the warnings met reading it."""
    spans = _sentence_spans(story)
    texts = [story[lo:hi] for lo, hi in spans]
    prepared = prepare_many(texts, language.parse_many, index.char_spans)
    fixes = parsed_misspellings(prepared, index, mg.VERB_FORMS | RAISE_FORMS | set(open_forms or ()))
    if fixes:  # "walks to the fountian": the fountain, warned once; its sentences parsed again with it a place
        named = index.with_aliases({" ".join(fix.wrong): fix.name for fix in fixes})
        again = [k for k, t in enumerate(texts) if named.char_spans(t) != index.char_spans(t)]
        for k, reparsed in zip(again, prepare_many([texts[k] for k in again], language.parse_many,
                                                   named.char_spans), strict=True):
            prepared[k] = reparsed
        index = named
    last_place: list[str | None] = [None]  # the place named last ("waves there", "walks to it" mean it)
    grammar = MotionGrammar(limits, open_forms, protagonist(story))
    steps: list[Step] = []
    warnings: list[str] = []
    # a sentence going from place to place, unless it also says what only the grammar reads
    # ("walks to the pond, turns around and waves", "walks to the stage while waving")
    placed = [_names_place(p.doc, p, index) and not _grammar_words(story[lo:hi])
              for p, (lo, hi) in zip(prepared, spans, strict=True)]
    docs = iter(prepared)

    def place_of(words: str, verb: VerbPhrase, parsed: ParsedText) -> list[Step] | None:
        """The Steps of a verb's words that name a place (None when they name none): a walk to
        places or a gesture at one read from the parse; several steps
        with the spans of their own words in `words` ("walks to the well, then to the gazebo")."""
        tokens = _tokens_of(words, verb, parsed)
        if not _names_place(tokens, parsed, index):
            return None
        said = words_of(tokens, parsed)
        if open_forms is None and not spotted(said, open_forms):
            # "She looks at the statue": no motion, but "walks there" means the statue
            named = [name for t in tokens if (name := scene_place(t, parsed, index)) is not None]
            if named:
                last_place[0] = named[-1]
            return []
        vw = verb_words(said, verb, parsed, index, open_forms)
        read = None if vw is None else read_all([vw], said, index, last_place[0], open_forms, limits.max_step_s)
        if read is None:  # "waves at the bench, then to the gate": verb by verb
            groups = verb_groups(said, parsed.story, index, open_forms)
            read = None if groups is None else \
                read_all(groups, said, index, last_place[0], open_forms, limits.max_step_s)
        if read is not None:
            got, last = read
            last_place[0] = last
            return got
        return None  # words no reader knows (word salad): the grammar reads the verb alone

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
    return ParseResult(steps, [fix.warning for fix in fixes if fix.warning] + warnings)


_NOT_PLACES = frozenset(NOT_PLACES) | lx.START_WORDS


def _names_place(tokens: Iterable[Token], parsed: ParsedText, index: LocationIndex) -> bool:
    """Whether the parse's tokens name a place: a scene place's noun, "there" / "home" (the place
    named before, the start), or what a to-phrase goes to ("walks to it", "to the libary")."""
    for t in tokens:
        if t.lower_ in ("there", "home") or (t.lower_ in ("it", "them", "that") and t.head.lower_ in TO):
            return True
        after = t.doc[t.i + 1:t.i + 3]
        if t.lower_ in TO and len(after) == 2 and after[0].lower_ in lx.DETERMINERS and \
                after[1].lower_ not in _NOT_PLACES and after[1].lower_ not in index.scene_words:
            return True  # a destination, named or not ("to the libary"), but no side nor the scene
        if t.lower_ == PLACE_NOUN and index.match(parsed.said(t)):
            return True
    return False


def _tokens_of(words: str, verb: VerbPhrase, parsed: ParsedText) -> list[Token]:
    """The parse's tokens of the verb's words (`words`: the story's words around the verb)."""
    at, _ = parsed.span(verb.token.idx, verb.token.idx + len(verb.token))
    start = parsed.story.rfind(words, 0, at + len(words))  # the words that hold the verb
    end = start + len(words)
    spans = (parsed.span(t.idx, t.idx + len(t)) for t in parsed.doc)
    return [t for t, (a, b) in zip(parsed.doc, spans, strict=True) if start <= a and b <= end]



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
        if words[i + 1] in mg.VERB_FORMS:
            return words[i]
    return None


def _sentence_spans(story: str) -> list[tuple[int, int]]:
    """[start, end) of each sentence, cut before the parse (at ! ? ; newlines and full stops)."""
    spans, last = [], 0
    for m in _SENTENCE_END.finditer(story):
        if story[last:m.start()].strip():
            spans.append((last, m.end()))
        last = m.end()
    if story[last:].strip():
        spans.append((last, len(story)))
    return spans

