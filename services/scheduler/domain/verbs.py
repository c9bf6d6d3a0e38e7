"""Spotting the verbs of a story clause (rules parser): movement, gesture and idle verbs from
the lexicon, and with a caption vocabulary the open verbs (open_vocabulary.py).

A word that is part of a location name ("the swings"), follows "the" ("the steps") or a
negation ("does not wave") is no verb; "say" counts only with a farewell after it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.open_vocabulary import unknown_verb

VerbFamily = Literal["move", "action", "wait", "open"]

KNOWN_FORMS = mg.VERB_FORMS
RAISE_FORMS = mg.RAISE_FORMS


@dataclass(frozen=True)
class Verb:
    pos: int  # token index in the clause
    lemma: str
    family: VerbFamily


def spot_verbs(tokens: Sequence[str], mask: Sequence[bool], open_forms: Mapping[str, str] | None) -> list[Verb]:
    """The verbs of a clause in order. `mask[i]` is True where token i belongs to a location
    name; `open_forms` maps caption verbs to lemmas (None: no open actions)."""
    verbs: list[Verb] = []
    for i, tok in enumerate(tokens):
        if mask[i]:
            continue
        nxt = tokens[i + 1 : i + 4]
        if tok in ("show", "shows", "showed", "showing") and ("way" in nxt or "direction" in nxt):
            verbs.append(Verb(i, "show", "action"))
            continue
        if tok in RAISE_FORMS and "up" in tokens[i + 1 : i + 6]:
            verbs.append(Verb(i, "raise", "action"))
            continue
        if tok in lx.NOT_VERBS or (i > 0 and tokens[i - 1] in ("the", "these", "those")):
            continue  # "the steps", "the swings": nouns
        family: VerbFamily | None = None
        if tok in mg.LOCOMOTION_FORMS:
            family, lemma = "move", mg.LOCOMOTION_FORMS[tok]
        elif tok in mg.GESTURE_FORMS:
            family, lemma = "action", mg.GESTURE_FORMS[tok]
        elif tok in mg.IDLE_FORMS:
            family, lemma = "wait", mg.IDLE_FORMS[tok]
        elif open_forms is not None and tok in open_forms:
            family, lemma = "open", open_forms[tok]
        if family is None:
            continue
        if lemma == "say" and not (lx.FAREWELLS & set(nxt)):
            continue
        if lemma in ("goodbye", "farewell") and verbs and verbs[-1].lemma in ("say", "wave"):
            continue
        if _negated(tokens, i):
            continue
        verbs.append(Verb(i, lemma, family))
    if not verbs and open_forms is not None:  # a verb no rule knows: an open action
        at = unknown_verb(tokens, mask, KNOWN_FORMS)
        if at is not None and not _negated(tokens, at):
            verbs.append(Verb(at, tokens[at], "open"))
    return verbs


def _negated(tokens: Sequence[str], i: int) -> bool:
    return any(t in lx.NEGATIONS for t in tokens[max(0, i - 3) : i])
