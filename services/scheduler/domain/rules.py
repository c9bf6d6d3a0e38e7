"""The place parser: the words of one verb that name scene places, read as Steps, where the
parse's own readers (story_reader.py: walks to places, legs, "there", "around", gestures and
waits at a place, misspellings) do not read them: a verb they do not know there ("looks at the
statue", "approaches the fountain", "makes her way to the bench", "goes back home"), several
verbs in one verb's words, "to it", an unknown place (UnknownLocation, with the nearest). It
also finds the story's misspelt destinations
once (spelling.py) and keeps the place named last ("waves there").

Pipeline: clauses (clauses.py) -> misspelt destinations corrected once per story, with a
warning (spelling.py) -> verbs in each clause (verbs.py) -> one Step per verb from the words
around it (here): destination (scene names and aliases, mentions.py; "there", "it", "back",
"home"), manner and style, duration and repetitions (quantities.py, read as the grammar reads
them), the gesture meant (gestures.py). Words that are part of a location name are never read as verbs or styles.
Text is only ever data: it picks among known locations, vocabulary contents and styles, and
durations are bounded by the settings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from services.scheduler.domain import clauses
from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.clauses import Clause
from services.scheduler.domain.errors import UnknownLocation
from services.scheduler.domain.gestures import gesture, sidestep, turn
from services.scheduler.domain.lexicon import speed_factor, style_of
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.mentions import Mention, Mentions, prep_before
from services.scheduler.domain.motion_grammar import STANDING_WAITS, VAGUE_MOVES
from services.scheduler.domain.open_vocabulary import OPEN, open_phrase
from services.scheduler.domain.quantities import quantities, stated_duration
from services.scheduler.domain.spelling import (
    Correction,
    corrected,
    destination_phrases,
    misspelt_destinations,
    near_match,
)
from services.scheduler.domain.steps import Step
from services.scheduler.domain.verbs import KNOWN_FORMS, RAISE_FORMS, Verb, spot_verbs


@dataclass
class ParseResult:
    steps: list[Step]
    warnings: list[str]


class RulesParser:
    """Story text -> Steps, grounded in one scene's location names."""

    def __init__(self, index: LocationIndex, max_step_s: float, open_forms: Mapping[str, str] | None = None) -> None:
        self.index = index
        self.max_step_s = max_step_s
        self.open_forms = open_forms  # caption verbs (open_vocabulary.caption_triggers); None: no open actions
        self.mentions = Mentions(index)
        self._verb_forms = KNOWN_FORMS | RAISE_FORMS | set(open_forms or ())

    # ---------------------------------------------------------------- entry point
    def begin(self, story: str) -> None:
        """Read the whole story once for misspelt destinations (the sentences come after)."""
        text = clauses.normalise(story)
        toks = (c.tokens for sentence in clauses.sentences(text) for c in clauses.split(sentence))
        self._fixes = misspelt_destinations(toks, self.index, self._verb_forms)
        self._warnings = [fix.warning for fix in self._fixes if fix.warning]
        self._last_mentioned: str | None = None

    @property
    def warnings(self) -> list[str]:
        return self._warnings

    @property
    def last_place(self) -> str | None:
        """The place mentioned last ("waves there" means it)."""
        return self._last_mentioned

    def remember(self, name: str) -> None:
        """`name` is the place mentioned last (a walk to it grounded elsewhere): "waves there" means it."""
        self._last_mentioned = name

    @property
    def misspellings(self) -> dict[str, str]:
        """The story's misspelt destinations and the location names they were taken to mean."""
        return {" ".join(fix.wrong): fix.name for fix in self._fixes}

    def corrected(self, tokens: list[str]) -> list[str]:
        """`tokens` with the story's misspelt destinations spelt as their names."""
        return corrected(tokens, self._fixes)

    def sentence_steps(self, sentence: str, normalised: bool = False) -> list[Step]:
        """The Steps of one sentence (after begin()), in performed order."""
        steps: list[Step] = []
        for part in [sentence] if normalised else clauses.sentences(clauses.normalise(sentence)):
            cs = clauses.split(part)
            for clause in cs:
                clause.tokens = corrected(clause.tokens, self._fixes)
            steps.extend(self._sentence(part, cs))
        return steps

    # ---------------------------------------------------------------- sentence level
    def _sentence(self, sentence: str, cs: list[Clause]) -> list[Step]:
        merged = clauses.glue(cs, self._verbs, lambda toks: bool(self.mentions.spans(toks, 0, len(toks))))
        steps: list[Step] = []
        for clause in merged:
            tokens, verbs = clause.tokens, clause.verbs
            source = " ".join(tokens)
            for k, verb in enumerate(verbs):
                start = 0 if k == 0 else verb.pos
                end = verbs[k + 1].pos if k + 1 < len(verbs) else len(tokens)
                step = self._step(tokens, start, verb, end, k + 1 < len(verbs), source)
                if step is not None:
                    steps.extend(step)
        for tokens in [c.tokens for c in merged] or [corrected(clauses.tokens(sentence), self._fixes)]:
            mentions = self.mentions.spans(tokens, 0, len(tokens))
            if mentions:  # "She looks at the statue. She walks there."
                self._last_mentioned = mentions[-1][0]
        return steps

    def _verbs(self, tokens: list[str]) -> list[Verb]:
        return spot_verbs(tokens, self.mentions.mask(tokens), self.open_forms)

    # ---------------------------------------------------------------- one verb
    def _step(
        self, tokens: list[str], lo: int, verb: Verb, hi: int, has_next: bool, source: str
    ) -> list[Step] | None:
        mask = self.mentions.mask(tokens)
        style = style_of(" ".join(t for j, t in enumerate(tokens[lo:hi], lo) if not mask[j]))
        duration, reps = stated_duration(tokens[lo:hi], self.max_step_s)
        after = verb.pos + 1
        mentions = self.mentions.spans(tokens, lo, hi)
        if verb.family == "move":
            return self._movement(tokens, lo, verb, hi, has_next, source, style, duration, mentions)
        place = None
        for name, s, _ in mentions:
            if prep_before(tokens, s, lo) in lx.ACTION_PLACE_PREPS:
                place = name
        if verb.family != "wait" and place is None and "there" in tokens[after:hi]:
            place = self._last_mentioned  # "waves there": the place named before this clause
        if mentions:
            self._last_mentioned = mentions[-1][0]
        if verb.family == "wait" and verb.lemma in STANDING_WAITS:  # "waits": standing, no travel
            return [Step("stand", "stand", style, place, duration, source=source)]
        if verb.family == "wait" and self.open_forms is None:  # no captions: the time walked, as the paper does
            return [Step("wander", "walk", style, place, duration, fill=True, source=source)]
        # "sits", "relaxes" with captions: matched to one, or named as missing (never walked instead)
        opened = verb.family in ("open", "wait")
        action = OPEN if opened else gesture(verb.lemma, tokens[after:hi], duration)
        text = open_phrase(tokens, verb.pos, hi, mask, verb.lemma) if opened else None
        # "kicks twice": that many segments, each a pick of its own (a stated time shared out)
        each = None if duration is None else duration / reps
        return [Step("action", action, style, place, each, source=source, text=text) for _ in range(reps)]

    def _movement(
        self, tokens: list[str], lo: int, verb: Verb, hi: int, has_next: bool, source: str,
        style: str | None, duration: float | None, mentions: list[Mention],
    ) -> list[Step] | None:
        after_tokens = tokens[verb.pos + 1 : hi]
        action, factor = mg.LOCOMOTION_VERBS[verb.lemma]
        factor *= speed_factor(tokens[lo:hi])
        if {"backwards", "backward"} & set(after_tokens):
            action = "walk-back"
        dest: str | None = None
        around_at: str | None = None
        for name, s, _ in mentions:
            if s <= verb.pos:
                continue
            prep = prep_before(tokens, s, verb.pos)
            if prep in ("around", "round"):
                around_at = around_at or name
            elif prep not in lx.NOT_DEST_PREPS:
                dest = name
                break
        if mentions:
            self._last_mentioned = mentions[-1][0]
        back = verb.lemma == "return" or "back" in after_tokens or verb.lemma == "back"
        to_start = False
        if dest is None:
            if ("there" in after_tokens or lx.pronoun_destination(after_tokens)) and self._last_mentioned:
                dest = self._last_mentioned
            elif lx.says_start(after_tokens):
                to_start = True
            else:
                fix = self._unknown_destination(after_tokens)
                if fix is not None:
                    dest = self._last_mentioned = fix.name
        bend = turn(after_tokens) if action == "walk" else None
        if bend is not None and dest is None and not to_start and not back:
            # "walks and turns left": a walk that bends a quarter turn (Timeline.wander)
            return [Step("wander", bend, style, None, duration, factor, source=source)]
        side = sidestep(after_tokens) if dest is None and not to_start else None
        if verb.lemma == "sidestep" and side is None:
            side = "walk-left"
        step_back = action == "walk-back" or (verb.lemma == "step" and back) or verb.lemma == "back"
        if dest is not None or to_start:
            return [Step("locomotion", action, style, dest, duration, factor, to_start=to_start,
                         source=source)]
        if side is not None or step_back:
            shift = distance_m(after_tokens) or 1.5
            return [Step("shift", side or "walk-back", style, None, duration, factor,
                         shift_m=shift, source=source)]
        if back:
            return [Step("locomotion", action, style, None, duration, factor, back=True,
                         source=source)]
        if around_at is not None:
            return [
                Step("locomotion", action, style, around_at, None, factor, source=source),
                Step("wander", action, style, around_at, duration, factor, source=source),
            ]
        if duration is None and (has_next or verb.lemma in VAGUE_MOVES):
            return None  # auxiliary or vague ("goes to dance", "comes in through the path")
        return [Step("wander", action, style, None, duration, factor, source=source)]

    def _unknown_destination(self, after: list[str]) -> Correction | None:
        """A destination phrase ("to the <noun>") that names no scene location is an error,
        unless it is close to a name that the spelling pass did not see as a destination (its
        phrase ended elsewhere): then it is taken to mean that name, with the same warning."""
        for words in destination_phrases(after, self.index):
            fix = near_match(words, self.index)
            if fix is None:
                phrase = " ".join(words)
                raise UnknownLocation(phrase, self.index.names, self.index.nearest(phrase))
            if fix.warning and fix.warning not in self._warnings:
                self._warnings.append(fix.warning)
            return fix
        return None


def distance_m(after: list[str]) -> float | None:
    """A sidestep's length: the first distance or step count said (a step 0.7 m), at most 5 m."""
    q = next((q for q in quantities(" ".join(after)) if q.kind in ("distance", "steps") and q.value > 0), None)
    if q is None:
        return None
    return min(q.value * (0.7 if q.kind == "steps" else 1.0), 5.0)
