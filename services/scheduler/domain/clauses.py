"""Cutting a story into sentences and clauses, the rules parser's first step.

normalise() lower-cases the story and protects the phrases a cut must not split ("a while",
"next to", "in front of", "2-second"); sentences() splits at sentence ends; split() cuts a
sentence at connectives ("then", "after that", ",", "and", "while", ...) into clauses; glue()
attaches verbless clauses ("Happily, she walks", "..., slowly") to a neighbour.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.verbs import Verb

_SENTENCE = re.compile(r"[!?;\n]+|\.(?!\d)")
_CONNECTIVE = re.compile(
    r"(,|\b(?:and then|then|after that|afterwards|afterward|finally|next|later on|later|and|"
    r"while|before|eventually|subsequently|lastly|at last|once there|when done|as soon as)\b)"
)
# connectives that start a new step in sequence (a comma after one does not replace it)
SEQUENCE = mg.SEQUENCE_CONNECTIVES
_TOKEN = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?|[a-z_']+(?:-[a-z]+)*")
_PROTECT = [
    (re.compile(r"\bfor a long while\b"), "for a long_while"),
    (re.compile(r"\b(a|little|short) while\b"), r"\1_while"),
    (re.compile(r"\ba_while\b"), "a_while"),
    (re.compile(r"\bnext to\b"), "next_to"),
    (re.compile(r"\band a half\b"), "and_a_half"),
    (re.compile(r"\bin front of\b"), "in_front_of"),
    (re.compile(r"\b(\d+(?:\.\d+)?)-(second|minute|sec|min)s?\b"), r"\1 \2"),
    (re.compile(r"\bminus (?=\d)"), "-"),
    (re.compile(r"\bn't\b"), " not"),
    (re.compile(r"\bbye-bye|bye bye\b"), "byebye"),
    (re.compile(r"\bgood-bye\b"), "goodbye"),
]
# a verbless clause starting with one of these continues the previous movement ("then to the gate")
CONTINUES_MOVE = mg.CONTINUES_MOVE


@dataclass
class Clause:
    conn: str  # the connective before it ("then", "while", ""); "" at a sentence's start
    tokens: list[str]
    verbs: list[Verb] = field(default_factory=list)  # set by glue()


def normalise(story: str) -> str:
    text = story.lower().replace("\u2019", "'")
    for pat, rep in _PROTECT:
        text = pat.sub(rep, text)
    return text


def sentences(text: str) -> list[str]:
    return [s for s in _SENTENCE.split(text) if s.strip()]


def tokens(text: str) -> list[str]:
    return _TOKEN.findall(text)


def split(sentence: str) -> list[Clause]:
    """The sentence's clauses (verbs not yet spotted), each with the connective before it."""
    parts = _CONNECTIVE.split(sentence)
    out: list[Clause] = []
    conn = ""
    for i, part in enumerate(parts):
        if i % 2 == 1:
            conn = part.strip() if part.strip() != "," or conn not in SEQUENCE else conn
            continue
        toks = _TOKEN.findall(part)
        if toks:
            out.append(Clause(conn, toks))
            conn = ""
    return out


def glue(clauses: list[Clause], spot: Callable[[list[str]], list[Verb]],
         names_place: Callable[[list[str]], bool]) -> list[Clause]:
    """Clauses with their verbs; a verbless clause joins its neighbour. `spot` finds a clause's
    verbs, `names_place` says whether tokens mention a scene location."""
    merged: list[Clause] = []
    pending: list[str] = []
    pending_conn = ""
    last_move = "walks"
    for idx, clause in enumerate(clauses):
        conn, toks = clause.conn, clause.tokens
        verbs = spot(toks)
        if not verbs and toks[0] in CONTINUES_MOVE and (names_place(toks) or toks[0] == "back"):
            toks = [last_move, *toks]  # "..., then to the library": same movement
            verbs = spot(toks)
        for v in verbs:
            if v.family == "move":
                last_move = toks[v.pos]
        if not verbs:
            if merged and conn not in SEQUENCE and idx > 0:
                merged[-1].tokens = merged[-1].tokens + toks
            else:
                pending += toks
                pending_conn = pending_conn or conn
            continue
        if pending:
            shift = len(pending)
            toks = pending + toks
            verbs = [Verb(v.pos + shift, v.lemma, v.family) for v in verbs]
            conn = pending_conn or conn
            pending, pending_conn = [], ""
        merged.append(Clause(conn, toks, verbs))
    if pending and merged:
        merged[-1].tokens = merged[-1].tokens + pending
    return merged

