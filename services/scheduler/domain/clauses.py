"""Cutting a story into sentences and clauses before any parse (the story's misspelt
destinations, spelling.py).

normalise() lower-cases the story and protects the phrases a cut must not split ("a while",
"next to", "in front of", "2-second"); sentences() splits at sentence ends; split() cuts a
sentence at connectives ("then", "after that", ",", "and", "while", ...) into clauses.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from services.scheduler.domain import motion_grammar as mg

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


@dataclass
class Clause:
    conn: str  # the connective before it ("then", "while", ""); "" at a sentence's start
    tokens: list[str]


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

