"""Misspelt destinations, read from the story's parse: "walks to the bech" is read as "walks to
the bench", with a warning that names both (story_reader parses the sentences that say one again,
the misspelling a place).

A destination phrase is the words after "to"/"towards"/"into"/"onto" and a determiner, up
to a word that ends it (a preposition, a connective, an adverb, a number, a verb). When a
phrase names no location but one of its trailing n-grams is within NEAR_MISS_CUTOFF of a
location name (LocationIndex.match), every occurrence of those words in the story is replaced
by the name, so that later mentions ("sits on the bech", "waves there") mean it too. A phrase
that is close to no name is left for the parser to report (UnknownLocation, with the nearest).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.locations import ARTICLES, LocationIndex, singular
from services.scheduler.domain.parsed_text import ParsedText

_TO = ("to", "towards", "toward", "into", "onto")
# words that end a destination phrase besides prepositions, adverbs, numbers and verbs
_ENDS = {"from", "through", "along", "and", "then", "while", "with", "as", "where", "again", "for", "in",
         "at", "until", "before", "after", "so", "because", "but", "or", "slowly", "quickly", "fast",
         "there"}
NOT_PLACES = ("left", "right", "side", "end", "middle", "way")  # "to the left", "to the end"


@dataclass(frozen=True)
class Correction:
    wrong: tuple[str, ...]  # the misspelt words as the story has them (lower case)
    name: str  # the canonical location they were taken to mean
    warning: str | None  # None when only the spelling of the form differed ("flower-bed")


def destination_phrases(tokens: Sequence[str], index: LocationIndex,
                        verb_forms: Collection[str] = ()) -> Iterator[list[str]]:
    """The words of each destination phrase in `tokens`, except those that name a side
    ("to the left") or the scene itself ("into the park"). `verb_forms` end a phrase after its
    first word too (its first word, after a determiner, is a noun: "to the rest area")."""
    for i, tok in enumerate(tokens):
        if tok not in _TO or i + 1 >= len(tokens) or tokens[i + 1] not in lx.DETERMINERS:
            continue
        words: list[str] = []
        for w in tokens[i + 2 : i + 6]:
            if (w in lx.DEST_PREPS or w in lx.ACTION_PLACE_PREPS or w in _ENDS or w.endswith("ly")
                    or w[0].isdigit() or w in mg.LOCOMOTION_FORMS or w in mg.GESTURE_FORMS
                    or (words and w in verb_forms)):
                break
            words.append(w)
        if words and words[0] not in NOT_PLACES and words[0] not in index.scene_words:
            yield words


def near_match(words: Sequence[str], index: LocationIndex) -> Correction | None:
    """The longest trailing n-gram of `words` that is close to a location name ("the old bech"
    -> 'bench'), else None."""
    for k in range(len(words)):
        m = index.match(" ".join(words[k:]))
        if m is not None:
            return Correction(tuple(words[k:]), m.name, m.warning)
    return None


def misspelt_destinations(clauses: Iterable[Sequence[str]], index: LocationIndex,
                          verb_forms: Collection[str]) -> list[Correction]:
    """Corrections for the destination phrases of `clauses` (token lists) that name no
    location exactly but nearly, in story order, one per misspelling."""
    found: dict[tuple[str, ...], Correction] = {}
    for toks in clauses:
        for words in destination_phrases(toks, index, verb_forms):
            if index.find([singular(w) for w in words if w not in ARTICLES]) is not None:
                continue  # names a location ("to the old bench")
            fix = near_match(words, index)
            if fix is not None and fix.wrong not in found:
                found[fix.wrong] = fix
    return list(found.values())

def parsed_misspellings(prepared: Iterable[ParsedText], index: LocationIndex,
                        verb_forms: Collection[str]) -> list[Correction]:
    """The misspelt destinations of the parsed texts, each once, in story order ("walks to the bech")."""
    return misspelt_destinations((part for parsed in prepared for part in _parts(parsed)), index, verb_forms)


_PHRASES = {("next", "to"): "next_to", ("in", "front", "of"): "in_front_of"}  # prepositions, no to-phrase


def _parts(parsed: ParsedText) -> Iterator[list[str]]:
    """The story's words of the parse, lower case, parted at punctuation and connectives; a word
    the tokenizer split without a space ("flower-bed", "king's") is one word."""
    part: list[str] = []
    for t in parsed.doc:
        said = parsed.said(t).lower().replace("\u2019", "'")
        if t.is_space or not said:
            continue
        joined = part and t.i > 0 and not t.doc[t.i - 1].whitespace_ and (said[0] in "-'" or part[-1].endswith("-"))
        if t.is_punct and said != "-" and not said.startswith("'"):
            yield from _cut(part)
            part = []
        elif joined:
            part[-1] += said
        else:
            part += said.split()
    yield from _cut(part)


def _cut(words: list[str]) -> Iterator[list[str]]:
    """`words` parted at the sequence connectives ("then", "after that", "and")."""
    part: list[str] = []
    k = 0
    while k < len(words):
        phrase = next((p for p in _PHRASES if tuple(words[k:k + len(p)]) == p), None)
        if phrase is not None:
            part.append(_PHRASES[phrase])
            k += len(phrase)
            continue
        conn = next((c for c in mg.PART_CONNECTIVES if tuple(words[k:k + len(c)]) == c), None)
        if conn is not None:
            if part:
                yield part
            part = []
            k += len(conn)
            continue
        part.append(words[k])
        k += 1
    if part:
        yield part
