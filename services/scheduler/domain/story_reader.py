"""Story text -> Steps: each sentence read by the grammar that knows its kind of words.

The text is parsed once (spaCy, language_model.py). A sentence that names a scene location
(or points back at one: "there", "it", "home") is read by the rules parser (rules.py), which
grounds places; a sentence that speaks of motion relative to the character (directions,
turns, standing, distances, speeds, counts, repeats: motion_language.py), or whose verbs the
rules do not know, is read by the motion grammar from its dependency parse. Each Step keeps
the characters of the story it came from (Step.span -> Segment.story_span).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from services.scheduler.domain.language_model import LanguageModel
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionGrammar, MotionLimits, prepare
from services.scheduler.domain.rules import ParseResult, RulesParser
from services.scheduler.domain.steps import Step


def read_story(story: str, index: LocationIndex, language: LanguageModel, limits: MotionLimits,
               open_forms: Mapping[str, str] | None = None) -> ParseResult:
    """The story's Steps in order and the warnings met reading it."""
    parsed = prepare(story, language.parse)
    rules = RulesParser(index, limits.max_step_s, open_forms)
    rules.begin(story)
    grammar = MotionGrammar(limits, open_forms)
    steps: list[Step] = []
    warnings: list[str] = []
    for sent in parsed.doc.sents:  # type: ignore[attr-defined]
        lo, hi = parsed.span(sent.start_char, sent.end_char)
        text = story[lo:hi]
        if not text.strip():
            continue
        place = rules.names_place(text)
        if not place and grammar.about_someone_else(sent):
            continue  # "The crowd cheers.": not the character's (a place named is its journey)
        relative = not place and not rules.turning_walk(text) and (
            grammar.speaks_relative(sent) or grammar.names_unknown_motion(sent) or not rules.spots_verbs(text))
        if relative:
            got, notes = grammar.sentence_steps(sent, parsed, limits.max_step_s)
            steps += got
            warnings += notes
        else:
            steps += _with_spans(rules.sentence_steps(text), story, lo, hi)
    return ParseResult(steps, rules.warnings + warnings)


def _with_spans(steps: list[Step], story: str, lo: int, hi: int) -> list[Step]:
    """The rules' steps with the characters of their clause (its first to last word, found in
    order in the sentence's own text), else the whole sentence."""
    low = story.lower()
    cursor = lo
    out = []
    for step in steps:
        span = (lo, hi)
        words = (step.source or "").split()
        if words:
            a = low.find(words[0].replace("_", " "), cursor, hi)
            b = low.find(words[-1].replace("_", " "), max(a, cursor), hi) if a >= 0 else -1
            if a >= 0 and b >= 0:
                span = (a, b + len(words[-1]))
                cursor = a
        out.append(replace(step, span=span))
    return out
