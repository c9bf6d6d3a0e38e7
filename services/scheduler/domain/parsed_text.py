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
    from spacy.tokens import Doc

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


def prepare(story: str, parse: Callable[[str], Doc]) -> ParsedText:
    """Parse `story` once, its subject noun phrases read as "he" (see the module doc)."""
    return prepare_many([story], lambda texts: [parse(t) for t in texts])[0]


def prepare_many(stories: list[str], parse_many: Callable[[list[str]], list[Doc]]) -> list[ParsedText]:
    """`prepare` for several texts, parsed in one batch."""
    texts = [_subjects_as_he(s) for s in stories]
    docs = parse_many([t for t, _ in texts])
    return [ParsedText(s, t, d, m) for s, (t, m), d in zip(stories, texts, docs, strict=True)]


def _subjects_as_he(story: str) -> tuple[str, list[int]]:
    """(the parse text, its character index -> the story's)."""
    out: list[str] = []
    to_story: list[int] = []
    last = 0
    for m in _SUBJECT.finditer(story):
        out.append(story[last:m.start()])
        to_story.extend(range(last, m.start()))
        word = "He" if m.group(0)[0].isupper() else "he"
        out.append(word)
        to_story.extend([m.start()] * (len(word) - 1) + [m.end() - 1])
        last = m.end()
    out.append(story[last:])
    to_story.extend(range(last, len(story) + 1))
    return "".join(out), to_story
