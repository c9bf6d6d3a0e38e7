"""Misspelt destinations, corrected once before the story is parsed: "walks to the bech" is
read as "walks to the bench", with a warning that names both.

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

from services.scheduler.domain import clauses
from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.mentions import normalized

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
            if index.find(normalized(words, 0, len(words))[0]) is not None:
                continue  # names a location ("to the old bench")
            fix = near_match(words, index)
            if fix is not None and fix.wrong not in found:
                found[fix.wrong] = fix
    return list(found.values())



def story_misspellings(story: str, index: LocationIndex, verb_forms: Collection[str]) -> list[Correction]:
    """The story's misspelt destinations, each once, read before the parse ("walks to the bech")."""
    text = clauses.normalise(story)
    return misspelt_destinations((c.tokens for sentence in clauses.sentences(text) for c in clauses.split(sentence)),
                                 index, verb_forms)
