"""A story text parsed once for the grammar of motion: the spaCy Doc and the map back to the story.

The small English model tags "a person waves" as a noun compound (the verb lost); the text is
parsed with such subject noun phrases read as "he", which it parses right, and every
character of the parse text maps back to the story's (Segment.story_span stays the story's).
The Doc is made here, in one batch for all the sentences that need it, and passed on: the
readers never parse again.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from services.scheduler.domain import motion_grammar as mg

if TYPE_CHECKING:
    from spacy.tokens import Doc, Token

_PERSON = sorted(mg.PERSON_NOUNS - {"he", "she", "they", "i", "we", "you", "someone", "somebody"}, key=len,
                 reverse=True)
_SUBJECT = re.compile(
    r"\b(?:a|an|the|this|that|one|some)\s+(?:(?:" + "|".join(sorted(mg.PERSON_ADJECTIVES, key=len, reverse=True))
    + r")\s+)?(?:" + "|".join(_PERSON) + r")\b|\b(?:someone|somebody|they)\b",
    re.IGNORECASE)


@dataclass
class ParsedText:
    """A text parsed for the grammar: the Doc of `parse_text` and the map back to the story."""

    story: str
    parse_text: str
    doc: Doc
    to_story: list[int]  # parse_text character index -> story character index (len + 1 entries)

    def span(self, start: int, end: int) -> tuple[int, int]:
        return self.to_story[start], self.to_story[end]

    def said(self, t: Token) -> str:
        """The story's words a token of the parse stands for: "pond" for the place noun said in
        its place, "a person" for "he", "" for a word the parse added."""
        a, b = self.span(t.idx, t.idx + len(t))
        return self.story[a:b]


def prepare(story: str, parse: Callable[[str], Doc]) -> ParsedText:
    """Parse `story` once, its subject noun phrases read as "he" (see the module doc)."""
    return prepare_many([story], lambda texts: [parse(t) for t in texts])[0]


def prepare_many(stories: list[str], parse_many: Callable[[list[str]], list[Doc]],
                 places: Callable[[str], list[tuple[int, int]]] | None = None) -> list[ParsedText]:
    """`prepare` for several texts, parsed in one batch. `places` gives the character spans of
    the scene's location names in a text: each is parsed as one plain noun (PLACE_NOUN), which
    the model reads right where it misreads the names' own words ("the bike rack": a verb
    'rack'; "the ice cream stand"); the story's words are what grounds the place."""
    texts = [_replaced(s, _replacements(s, places)) for s in stories]
    docs = parse_many([t for t, _ in texts])
    return [ParsedText(s, t, d, m) for s, (t, m), d in zip(stories, texts, docs, strict=True)]


PLACE_NOUN = "door"  # a noun the small model tags and attaches as one in every position tried
_VERB_FORMS = frozenset(mg.LOCOMOTION_FORMS) | frozenset(mg.GESTURE_FORMS) | frozenset(mg.IDLE_FORMS)
# "Eva walks": a name opening the sentence before a verb's -s form (the small model reads some
# names as nouns; "While walking" is no name)
_NAME = re.compile(r"^\s*([A-Z][a-z]+)(?=\s+([a-z]+))")
_NOT_NAMES = frozenset({"then", "first", "next", "finally", "later", "now", "after", "afterwards", "he", "she",
                        "they", "it", "we", "you", "i", "there", "here", "so", "and", "but", "once", "again",
                        "while", "as", "when", "before", "still", "also", "just", "soon", "suddenly"})
# ", bows", "and waves both hands": a verb after a joiner, in a sentence that names a place
_JOINED_VERB = re.compile(r"(?:,|\band\b|\bthen\b)\s+(?=([a-z]+)\b)")


def _replacements(story: str, places: Callable[[str], list[tuple[int, int]]] | None) -> list[tuple[int, int, str]]:
    """(start, end, parse word) of the subjects read as "he", the place names read as
    PLACE_NOUN and, in a sentence naming a place, "he" said before each joined verb ("walks to
    the sofa and waves both hands": the model makes 'waves' a noun conjoined to the place,
    "walks to the kiosk, bows, walks": 'bows' a subject), in order, not overlapping (a subject wins)."""
    subjects = [(m.start(), m.end(), "He" if m.group(0)[0].isupper() else "he") for m in _SUBJECT.finditer(story)]
    name = _NAME.match(story)
    if name and name.group(1).lower() not in _NOT_NAMES and name.group(2) in _VERB_FORMS and \
            name.group(2).endswith("s") and not name.group(1).lower().endswith("ly"):
        subjects.append((name.start(1), name.end(1), "He"))
    named = [(a, b, PLACE_NOUN) for a, b in places(story)] if places is not None else []
    joined = [(m.end(), m.end(), "he ") for m in _JOINED_VERB.finditer(story)
              if m.group(1) in _VERB_FORMS and m.group(1).endswith("s")] if named else []
    out: list[tuple[int, int, str]] = []
    for a, b, word in sorted(subjects + named + joined):
        if out and a < out[-1][1]:
            continue
        out.append((a, b, word))
    return out


def _replaced(story: str, replacements: list[tuple[int, int, str]]) -> tuple[str, list[int]]:
    """(the parse text, its character index -> the story's)."""
    out: list[str] = []
    to_story: list[int] = []
    last = 0
    for start, end, word in replacements:
        out.append(story[last:start])
        to_story.extend(range(last, start))
        out.append(word)
        # a word said in place of others spans them; a word added spans nothing (the next word's start)
        to_story.extend([start] * (len(word) - 1) + [end - 1] if end > start else [start] * len(word))
        last = end
    out.append(story[last:])
    to_story.extend(range(last, len(story) + 1))
    return "".join(out), to_story
