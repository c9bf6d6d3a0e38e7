"""Who is in the story, and whose each clause is: the cast, each clause given to its subject.

Characters are proper names ("Anna", "Mary Ann") and person noun phrases whose first mention
is a subject ("The old man waits", "a child runs"; "calls out to a friend. The friend waves
back." is one character's story, as before). Pronouns resolve to the latest subject of their
gender ("she" -> the latest woman; a name or noun of unknown gender takes any), "they",
"both" and "each other" to the latest group of characters (or everyone named so far), "the
other" to whoever was not the latest subject.

The sentence is cut where a new subject begins (with the connective in front of it: "while",
"after", "then", "and"), and each clause keeps the story characters it came from. Its text for
the single-character reader is the clause without the connective and without the other
characters it names ("Anna waves at Ben" -> "Anna waves" plus a 'face' interaction), so the
reader plans it exactly as it would a one-character story. The small English model tags
"the old man waves" as a noun phrase, so the rules here read the surface (tags only where
they are dependable: proper nouns, prepositions, possessives).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.errors import TooManyCharacters, UnknownCharacter
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.vocabulary import canonical_style

if TYPE_CHECKING:
    from spacy.tokens import Doc, Token

    from services.scheduler.domain.language_model import LanguageModel

Gender = Literal["f", "m"]
Relation = Literal["clock", "sentence", "with", "after", "before"]
InteractionWord = Literal["walk_to", "follow", "face", "meet", "wait_for"]

# person nouns that make a character when their first mention is a subject, with a gender where
# the word gives one
PERSON_NOUNS: dict[str, Gender | None] = {
    "man": "m", "woman": "f", "boy": "m", "girl": "f", "child": None, "kid": None, "lady": "f",
    "gentleman": "m", "teenager": None, "toddler": None, "grandmother": "f", "grandfather": "m",
    "grandma": "f", "grandpa": "m", "mother": "f", "father": "m", "mom": "f", "dad": "m",
    "stranger": None, "visitor": None, "guard": None, "musician": None, "dancer": None,
    "runner": None, "jogger": None, "student": None, "teacher": None, "doctor": None,
    "tourist": None, "friend": None, "waiter": None, "waitress": "f", "king": "m", "queen": "f",
    "person": None, "couple": None, "gardener": None, "clown": None, "soldier": None,
}
FEMALE_NAMES = frozenset("""anna mia emma olivia sophia sofia ava isabella lily grace chloe zoe emily hannah
lucy sarah laura julia maria nina eva ella clara alice rose ruth amy kate lena lisa mary ann jane
sara elena marta yuki aiko fatima leila maya nora ida greta ines paula rita vera""".split())
MALE_NAMES = frozenset("""ben leo tom sam max jack noah liam lucas oliver james john paul peter mark luke
adam david daniel michael omar ali ravi kenji hiro carl karl felix hugo ivan jan otto oscar tim
bob joe dan ray ed fred george harry henry jim kai""".split())
# the motion style a person noun gives its character ("a child" moves childishly)
NOUN_STYLES = {"child": "childish", "kid": "childish", "toddler": "childish", "grandmother": "old",
               "grandfather": "old", "grandma": "old", "grandpa": "old"}
# "two friends", "the three children": a counted group of people, a character each ("the first
# friend", "the second friend", ...), "they" the group; the plural of each person noun
COUNT_WORDS = {"two": 2, "three": 3, "four": 4, "five": 5, "six": 6}
ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth")
_IRREGULAR_PLURALS = {"man": "men", "woman": "women", "child": "children", "gentleman": "gentlemen",
                      "person": "people", "lady": "ladies"}
PERSON_PLURALS = {_IRREGULAR_PLURALS.get(n, n + "s"): n for n in PERSON_NOUNS if n != "couple"}
SUBJECT_PRONOUNS: dict[str, Gender | None] = {"she": "f", "he": "m"}
OBJECT_PRONOUNS: dict[str, Gender | None] = {"her": "f", "him": "m"}
GROUP_WORDS = frozenset({"they", "them", "both", "everyone", "everybody", "all"})
# words in front of a subject that start a clause, and what they say about its time
CONNECTIVES = frozenset({"and", "then", "while", "after", "before", "as", "when", "once", "meanwhile",
                         "next", "finally", "later", "afterwards", "afterward", "that", "at", "the", "same",
                         "time", "simultaneously", "first", "but", "so", "until", "now", ","})
WITH_WORDS = frozenset({"while", "as", "meanwhile", "simultaneously"})
SEQUENCE_WORDS = frozenset({"then", "next", "finally", "later", "afterwards", "afterward"})
SUBORDINATE_AFTER = frozenset({"after", "once", "when"})
DETERMINERS = frozenset({"the", "a", "an", "this", "that", "one"})
NOT_NAMES = frozenset({"i", "then", "first", "finally", "next", "later", "meanwhile", "after", "before", "while",
                       "when", "once", "both", "they", "she", "he", "slowly", "quickly", "suddenly", "together",
                       "monday", "tuesday", "wednesday", "thursday", "friday", "saturday", "sunday", "january",
                       "february", "march", "april", "may", "june", "july", "august", "september", "october",
                       "november", "december", "christmas", "easter", "god", "mr", "mrs", "ms", "dr"})
# a gesture aimed at someone: "waves at Ben", "bows to her", "greets Ben" (no preposition)
FACE_PREPS = frozenset({"to", "at", "toward", "towards", ""})
# a verb and a preposition in front of a character -> what ties the two tracks
MOVE_LEMMAS = frozenset({"walk", "run", "go", "jog", "hurry", "head", "come", "stroll", "rush", "dash", "return",
                         "move", "step", "sprint", "wander", "race", "approach", "join", "march", "limp"})
TO_PREPS = ("to", "towards", "toward", "up to")
FOLLOW_LEMMAS = frozenset({"follow", "trail", "chase", "shadow"})
MEET_LEMMAS = frozenset({"meet"})
WAIT_LEMMAS = frozenset({"wait"})
# gestures aimed at someone whose own word the motion vocabulary lacks: what the reader plays
GESTURE_FOR = {"greet": "waves", "salute": "waves", "hail": "waves"}


@dataclass
class Character:
    """One person of the story."""

    name: str  # as the story first gives it: "Anna", "the old man"
    key: str  # what later mentions match: the lower-cased name, or the head noun
    gender: Gender | None
    style: str | None = None  # "the old man" -> 'old'
    mentions: list[str] = field(default_factory=list)  # other words used for it ("she", "the other")
    acts: bool = False  # subject of at least one clause
    extra: bool = False  # a person first met as an object ("calls out to a friend"): not of the cast


@dataclass
class ClauseInteraction:
    """A tie between the clause's subjects and other characters, at a place in the clause."""

    kind: InteractionWord
    others: list[str]  # character names
    at: int  # story offset of the words it came from (orders it among the clause's steps)
    place: str | None = None  # 'meet': the canonical location named in the clause
    source: str = ""


@dataclass
class CastClause:
    """One clause of the story and the characters who do it."""

    index: int
    sentence: int
    subjects: list[str]  # character names
    span: tuple[int, int]  # story offsets [lo, hi) of the clause (connective included)
    text: str  # what the single-character reader reads
    chunks: list[tuple[int, int, int]]  # (offset in text, story offset, length) of each kept piece
    relation: Relation = "clock"
    partner: int | None = None  # the clause `relation` refers to
    predicate: str = ""  # `text` after its subject ("walks to the bench"): what "does the same" repeats
    interactions: list[ClauseInteraction] = field(default_factory=list)

    def story_offset(self, i: int) -> int:
        """The story offset of character i of `text`."""
        for at, lo, n in self.chunks:
            if at <= i < at + n:
                return lo + i - at
        return self.span[0] if not self.chunks or i < self.chunks[0][0] else self.chunks[-1][1] + self.chunks[-1][2]


@dataclass
class CastReading:
    characters: list[Character]
    clauses: list[CastClause]
    warnings: list[str] = field(default_factory=list)

    def names(self) -> list[str]:
        return [c.name for c in self.characters]


@dataclass
class _Mention:
    lo: int  # first token
    hi: int  # one past the last token
    kind: Literal["name", "noun", "pronoun", "group", "other", "each_other", "counted", "one_of"]
    word: str  # lower-cased surface
    head: str = ""  # a noun's (a counted group's: the singular person noun)
    count: int = 0  # a counted group's people
    adjectives: tuple[str, ...] = ()
    gender: Gender | None = None
    subject: bool = False
    refs: list[str] = field(default_factory=list)  # resolved character names
    unresolved: bool = False  # a word for a character that refers to nobody of the story


_WORD = re.compile(r"[A-Za-z]+")
_NOT_A_NAME = NOT_NAMES | DETERMINERS | CONNECTIVES | frozenset(
    "it its his her their them we you my our your these those here there if also again soon two three "
    "in on to from with into onto of for by up down over".split())


def may_have_cast(story: str) -> bool:
    """Whether the story may name two people or more (a quick look at its words, before any
    parse): capitalised words that could be names, person nouns. False means one character for
    certain, and the story plans as before without loading the English model."""
    seen: set[str] = set()
    before = ""
    for m in _WORD.finditer(story):
        word = m.group()
        low = word.lower()
        if before in COUNT_WORDS and low in PERSON_PLURALS:
            return True  # "two friends"
        before = low
        if low in PERSON_NOUNS or (word[0].isupper() and low not in _NOT_A_NAME and not low.endswith("ly")
                                   and low not in mg.LOCOMOTION_FORMS and low not in mg.GESTURE_FORMS
                                   and low not in mg.IDLE_FORMS):
            seen.add(low)
            if len(seen) >= 2:
                return True
    return False


def _sentence_spans(story: str) -> list[tuple[int, int]]:
    from services.scheduler.domain.story_reader import _sentence_spans as spans

    return spans(story)


class _Resolver:
    """Characters met so far and what the latest clauses were about."""

    def __init__(self) -> None:
        self.characters: list[Character] = []
        self.last_subjects: list[str] = []
        self.last_group: list[str] = []
        self.recent: list[str] = []  # names, most recent last

    def by_name(self, name: str) -> Character:
        return next(c for c in self.characters if c.name == name)

    def touch(self, names: list[str]) -> None:
        for n in names:
            if n in self.recent:
                self.recent.remove(n)
            self.recent.append(n)

    def people(self) -> list[str]:
        return [c.name for c in self.characters if not c.extra]

    def find(self, m: _Mention) -> Character | None:
        key = m.word if m.kind == "name" else m.head
        for c in self.characters:
            if c.key == key:
                return c
        return None

    def add(self, m: _Mention, surface: str, extra: bool = False) -> Character:
        if m.kind == "name":
            gender: Gender | None = "f" if m.word in FEMALE_NAMES else "m" if m.word in MALE_NAMES else None
            if gender is None and m.word.endswith("a") and " " not in m.word:
                gender = "f"  # most given names ending in -a are women's (Zara, Paola, Sakura)
            c = Character(surface, m.word, gender)
        else:
            style = next((canonical_style(a) for a in m.adjectives if canonical_style(a)), None)
            c = Character(surface, m.head, PERSON_NOUNS.get(m.head), style or NOUN_STYLES.get(m.head), extra=extra)
        self.characters.append(c)
        return c

    def pronoun(self, gender: Gender | None, exclude: list[str], subject: bool) -> list[str]:
        people = set(self.people())
        pool = self.last_subjects + [n for n in reversed(self.recent) if n not in self.last_subjects]
        pool = [n for n in pool if n in people]
        if not subject:
            pool = [n for n in reversed(self.recent) if n not in exclude] + [n for n in pool if n not in exclude]
        pool = [n for n in pool if n not in exclude]
        # a character of the pronoun's gender first; one of unknown gender only when none is
        for ok in ((lambda g: gender is None or g == gender), (lambda g: g is None)):
            for n in pool:
                if ok(self.by_name(n).gender):
                    return [n]
        return []

    def counted(self, m: _Mention, subject: bool) -> list[str]:
        """The characters of a counted group ("two friends"): those of the latest one of that noun
        and size, else (a subject) new ones, "the first friend", "the second friend", ..."""
        ordinals = [f"{ORDINALS[k]} {m.head}" for k in range(m.count)] if m.count <= len(ORDINALS) else []
        known = [c for c in self.characters if c.key in ordinals]
        if ordinals and len(known) == m.count:
            return [c.name for c in known]
        if not subject or not ordinals:
            return []
        style = next((canonical_style(a) for a in m.adjectives if canonical_style(a)), None)
        made = [Character(f"the {key}", key, PERSON_NOUNS.get(m.head), style or NOUN_STYLES.get(m.head))
                for key in ordinals]
        self.characters += made
        return [c.name for c in made]

    def group(self, exclude: list[str]) -> list[str]:
        if len(self.last_group) >= 2:
            return list(self.last_group)
        return [n for n in self.people() if n not in exclude]

    def names(self) -> list[str]:
        return self.people()

    def other(self, subjects: list[str]) -> list[str]:
        base = subjects or self.last_subjects
        people = set(self.people())
        pool = [n for n in reversed(self.recent) if n not in base and n in people]
        return pool[:1]


def _mentions(doc: Doc, located: list[bool]) -> list[_Mention]:
    """Person mentions in one sentence's tokens, left to right."""
    out: list[_Mention] = []
    toks = list(doc)
    i = 0
    while i < len(toks):
        t = toks[i]
        low = t.lower_
        if located[i]:
            i += 1
            continue
        if low in ("each", "one") and i + 1 < len(toks) and toks[i + 1].lower_ in ("other", "another"):
            out.append(_Mention(i, i + 2, "each_other", "each other"))
            i += 2
            continue
        if low == "one" and i + 2 < len(toks) and toks[i + 1].lower_ == "of" and toks[i + 2].lower_ == "them":
            out.append(_Mention(i, i + 3, "one_of", "one of them"))  # the group's first; "the other" the next
            i += 3
            continue
        if low == "the" and i + 1 < len(toks) and toks[i + 1].lower_ in ("other", "others"):
            j = i + 2
            if j < len(toks) and toks[j].lower_ in PERSON_NOUNS:
                j += 1
            out.append(_Mention(i, j, "other", "the other"))
            i = j
            continue
        if t.tag_ == "PRP" and (low in SUBJECT_PRONOUNS or low in OBJECT_PRONOUNS or low in ("they", "them")):
            kind: Literal["pronoun", "group"] = "group" if low in ("they", "them") else "pronoun"
            gender = SUBJECT_PRONOUNS.get(low) or OBJECT_PRONOUNS.get(low)
            out.append(_Mention(i, i + 1, kind, low, gender=gender))
            i += 1
            continue
        if low in ("everyone", "everybody"):
            out.append(_Mention(i, i + 1, "group", low))
            i += 1
            continue
        if low == "both" and (i + 1 >= len(toks) or toks[i + 1].lower_ not in ("hands", "arms", "feet", "legs")):
            j = i + 3 if i + 2 < len(toks) and toks[i + 1].lower_ == "of" else i + 1
            out.append(_Mention(i, j, "group", "both"))
            i = j
            continue
        counted = _counted(toks, i, located)
        if counted is not None:
            out.append(counted)
            i = counted.hi
            continue
        if low in DETERMINERS:
            j = i + 1
            adjs = []
            while j < len(toks) and toks[j].pos_ == "ADJ" and not located[j]:
                adjs.append(toks[j].lower_)
                j += 1
            if j < len(toks) and toks[j].lower_ in PERSON_NOUNS and toks[j].tag_ != "VBZ" and not located[j]:
                head = toks[j].lower_
                ordinal = next((a for a in adjs if a in ORDINALS), None)  # "the second friend": of a counted group
                out.append(_Mention(i, j + 1, "noun", " ".join(x.lower_ for x in toks[i:j + 1]),
                                    head=head if ordinal is None else f"{ordinal} {head}", adjectives=tuple(adjs)))
                i = j + 1
                continue
        if _name_like(t):
            j = i + 1
            while j < len(toks) and _name_like(toks[j]) and not located[j]:
                j += 1
            word = " ".join(x.lower_ for x in toks[i:j])
            out.append(_Mention(i, j, "name", word))
            i = j
            continue
        i += 1
    return out


def _counted(toks: list[Token], i: int, located: list[bool]) -> _Mention | None:
    """A counted group of people at token i: "(the|both|all) two (old) friends", or None."""
    j = i + 1 if toks[i].lower_ in ("the", "both", "all", "these", "those") else i
    if j >= len(toks) or toks[j].lower_ not in COUNT_WORDS:
        return None
    count = COUNT_WORDS[toks[j].lower_]
    k = j + 1
    adjs = []
    while k < len(toks) and toks[k].pos_ == "ADJ" and not located[k]:
        adjs.append(toks[k].lower_)
        k += 1
    if k >= len(toks) or toks[k].lower_ not in PERSON_PLURALS or located[k]:
        return None
    return _Mention(i, k + 1, "counted", " ".join(x.lower_ for x in toks[i:k + 1]), head=PERSON_PLURALS[toks[k].lower_],
                    count=count, adjectives=tuple(adjs))


def _name_like(t: Token) -> bool:
    text = t.text
    return (len(text) > 1 and text[0].isupper() and text.isalpha() and t.lower_ not in NOT_NAMES
            and (t.pos_ == "PROPN" or (t.i > 0 and t.lower_ not in PERSON_NOUNS)))


def _at_clause_start(toks: list[Token], lo: int) -> bool:
    """Whether the words before token `lo` leave it at the start of a clause: the sentence's
    start, a connective ("while", "and", "then", ","), a subordinating word, or an adverb."""
    j = lo - 1
    while j >= 0 and toks[j].pos_ == "SPACE":
        j -= 1
    if j < 0:
        return True
    t = toks[j]
    if t.lower_ in CONNECTIVES - {"the", "at", "same", "that"} or t.pos_ in ("PUNCT", "SCONJ", "CCONJ"):
        return True
    return t.dep_ == "mark" or (t.pos_ == "ADV" and t.lower_ not in ("to", "towards"))


def _joins(between: list[Token]) -> bool:
    """Whether the words between two mentions make them one group: "and", ",", and at most a
    possessive and a noun before a name ("Anna and her friend Ben")."""
    words = [t.lower_ for t in between]
    if not words or not any(w in ("and", ",") for w in words):
        return False
    if words[0] not in ("and", ","):
        return False
    rest = [t for t in between if t.lower_ not in ("and", ",")]
    if not rest:
        return True
    return len(rest) <= 3 and (rest[0].tag_ == "PRP$" or rest[0].pos_ == "DET") and all(
        t.pos_ in ("ADJ", "NOUN") for t in rest[1:])


def _group_subjects(toks: list[Token], ms: list[_Mention]) -> list[list[int]]:
    """Mention indices of each subject group: a clause-start mention, with the mentions joined
    to it by 'and' or ',', followed by a word that is not a break (a verb, an adverb)."""
    groups: list[list[int]] = []
    k = 0
    while k < len(ms):
        m = ms[k]
        if not _at_clause_start(toks, m.lo) or m.kind == "each_other":
            k += 1
            continue
        members = [k]
        end = m.hi
        while k + 1 < len(ms) and _joins(toks[end:ms[k + 1].lo]):
            k += 1
            members.append(k)
            end = ms[k].hi
        nxt = toks[end] if end < len(toks) else None
        if nxt is not None and nxt.text == ",":  # "Ben, who is tired, walks", "Ben, too, walks"
            close = next((j for j in range(end + 1, min(end + 10, len(toks))) if toks[j].text == ","), None)
            after = toks[close + 1] if close is not None and close + 1 < len(toks) else None
            if after is not None and (after.pos_ in ("VERB", "AUX") or after.lower_ in mg.LOCOMOTION_FORMS
                                      or after.lower_ in mg.GESTURE_FORMS or after.lower_ in mg.IDLE_FORMS):
                nxt = after
        if nxt is not None and nxt.pos_ not in ("PUNCT", "CCONJ", "ADP") and nxt.tag_ != "POS":
            groups.append(members)
        k += 1
    return groups


def read_cast(story: str, language: LanguageModel, index: LocationIndex, max_characters: int) -> CastReading:
    """The story's characters and clauses. Raises TooManyCharacters above `max_characters` and
    UnknownCharacter for a pronoun or 'the other' that refers to nobody of the story."""
    spans = [(lo + len(story[lo:hi]) - len(story[lo:hi].lstrip()), hi) for lo, hi in _sentence_spans(story)]
    docs = language.parse_many([story[lo:hi] for lo, hi in spans])
    res = _Resolver()
    clauses: list[CastClause] = []
    warnings: list[str] = []
    errors: list[UnknownCharacter] = []  # raised only for a story of several characters
    extras: list[str] = []  # clauses about people who are not of the cast
    for s, ((lo, _), doc) in enumerate(zip(spans, docs, strict=True)):
        toks = list(doc)
        located = _located(doc, index)
        ms = _mentions(doc, located)
        groups = _group_subjects(toks, ms)
        for g in groups:
            for k in g:
                ms[k].subject = True
        starts = [0] + [_clause_start(toks, ms[g[0]].lo) for g in groups[1:]] if groups else [0]
        bounds = starts + [len(toks)]
        sentence_clauses: list[CastClause] = []
        for c in range(len(bounds) - 1):
            a, b = bounds[c], bounds[c + 1]
            if a >= b:
                continue
            group = groups[c] if c < len(groups) else []
            subjects = _resolve_subjects([ms[k] for k in group], res, story, lo, toks)
            if group and not subjects:  # "The friend waves back.": an extra's, not the cast's
                clauses.append(CastClause(len(clauses), s, [], _span(story, lo, toks, a, b), "", []))
                extras.append(story[clauses[-1].span[0]:clauses[-1].span[1]].strip(" ,;.!?"))
                continue
            if not subjects:
                subjects = list(res.last_subjects)
            clause_ms = [m for m in ms if a <= m.lo < b and not m.subject]
            for m in clause_ms:
                _resolve_object(m, res, subjects, story, lo, toks)
            sub_lo = ms[group[0]].lo if group else a
            sub_hi = ms[group[-1]].hi if group else a
            clause = _clause(story, lo, toks, a, b, (sub_lo, sub_hi), subjects, clause_ms, index, s, len(clauses),
                             errors)
            errors += [UnknownCharacter(m.word, [], "story") for k in group if (m := ms[k]).unresolved]
            _same_as_before(clause, clauses)
            clause.relation = _relation(toks, a, sub_lo, c == 0)
            if clause.relation == "sentence" and sentence_clauses and set(subjects) & set(
                    sentence_clauses[-1].subjects):
                clause.relation = "clock"  # "Anna greets Ben and they walk": after what she does
            if subjects:
                res.last_subjects = list(subjects)
                res.touch(subjects)
                if len(subjects) >= 2:
                    res.last_group = list(subjects)
            for m in clause_ms:
                res.touch(m.refs)
            clauses.append(clause)
            sentence_clauses.append(clause)
        _link(sentence_clauses, clauses)
    for cl in clauses:
        for n in cl.subjects:
            res.by_name(n).acts = True
    cast = [c for c in res.characters if not c.extra and (c.acts or _named_in_interaction(c.name, clauses))]
    if len(cast) >= 2 and errors:
        raise UnknownCharacter(errors[0].name, [c.name for c in cast], "story")
    if len(cast) >= 2:
        names = ", ".join(c.name for c in cast)
        warnings += [f"'{x}' is about someone who is not one of the characters ({names}); left out." for x in extras]
    if len(cast) > max_characters:
        names = ", ".join(c.name for c in cast)
        raise TooManyCharacters(
            f"The story has {len(cast)} characters ({names}); the limit is {max_characters}.", "story")
    return CastReading(cast, clauses, warnings)


_SAME = re.compile(r"\b(?:do|does|did) (?:the same|so|likewise)\b|\bfollows? suit\b|\bcopies (?:him|her|them)\b")


def _same_as_before(clause: CastClause, before: list[CastClause]) -> None:
    """"Ben does the same": the latest clause of someone else, done by this clause's subjects
    (its words read again, its ties to others kept)."""
    if not clause.subjects or not _SAME.search(clause.text.lower()):
        return
    prev = next((c for c in reversed(before) if c.subjects and c.predicate and set(c.subjects) != set(clause.subjects)),
                None)
    if prev is None:
        return
    who = "They" if len(clause.subjects) > 1 else clause.text.split()[0]
    clause.text = f"{who} {prev.predicate}"
    clause.chunks = []
    clause.predicate = prev.predicate
    clause.interactions += [replace_tie(i, clause.subjects) for i in prev.interactions
                            if i.kind != "meet" and [o for o in i.others if o not in clause.subjects]]


def replace_tie(tie: ClauseInteraction, subjects: list[str]) -> ClauseInteraction:
    return ClauseInteraction(tie.kind, [o for o in tie.others if o not in subjects], tie.at, tie.place, tie.source)


def _named_in_interaction(name: str, clauses: list[CastClause]) -> bool:
    return any(name in i.others for cl in clauses for i in cl.interactions)


def _clause_start(toks: list[Token], subject_lo: int) -> int:
    j = subject_lo
    while j > 0 and (toks[j - 1].lower_ in CONNECTIVES or toks[j - 1].dep_ == "mark"):
        j -= 1
    return j


def _relation(toks: list[Token], a: int, sub_lo: int, first: bool) -> Relation:
    words = [t.lower_ for t in toks[a:sub_lo]]
    joined = " ".join(words)
    if "after that" in joined or any(w in SEQUENCE_WORDS for w in words):
        return "clock"
    if any(w in WITH_WORDS for w in words) or "same time" in joined:
        return "with"
    if any(w in SUBORDINATE_AFTER for w in words):
        return "after"
    if "before" in words:
        return "before"
    return "clock" if first else "sentence"


def _link(sentence: list[CastClause], every: list[CastClause]) -> None:
    """Each clause's partner: a subordinate's main clause (the next one when it comes first);
    'with' without a clause in the sentence to go with ("Meanwhile, ...") goes with the start
    of the sentence before."""
    for i, cl in enumerate(sentence):
        if cl.relation in ("with", "after", "before"):
            if len(sentence) == 1:
                if cl.relation == "with":
                    prev = [c for c in every if c.sentence == cl.sentence - 1]
                    cl.partner = prev[0].index if prev else None
                else:
                    cl.relation = "clock"
                continue
            cl.partner = sentence[i + 1].index if i == 0 else sentence[i - 1].index


def _resolve_subjects(group: list[_Mention], res: _Resolver, story: str, base: int,
                      toks: list[Token]) -> list[str]:
    names: list[str] = []
    for m in group:
        surface = story[base + toks[m.lo].idx: base + toks[m.hi - 1].idx + len(toks[m.hi - 1])]
        if m.kind in ("name", "noun"):
            c = res.find(m)
            if c is None:
                c = res.add(m, surface if m.kind == "name" else surface[0].lower() + surface[1:])
            elif surface.lower() != c.name.lower() and surface.lower() not in c.mentions:
                c.mentions.append(surface.lower())
            m.refs = [c.name]
        elif m.kind == "pronoun":
            m.refs = res.pronoun(m.gender, [], subject=True)
        elif m.kind == "group":
            m.refs = res.group([])
        elif m.kind == "counted":
            m.refs = res.counted(m, subject=True)
        elif m.kind == "one_of":
            m.refs = res.group([])[:1]
        elif m.kind == "other":
            m.refs = res.other([])
            if not m.refs:
                raise UnknownCharacter(m.word, res.names(), "story")
        m.refs = [n for n in m.refs if not res.by_name(n).extra]
        for n in m.refs:
            c = res.by_name(n)
            if m.kind not in ("name", "noun") and m.word not in c.mentions:
                c.mentions.append(m.word)
            if n not in names:
                names.append(n)
    return names


def _resolve_object(m: _Mention, res: _Resolver, subjects: list[str], story: str, base: int,
                    toks: list[Token]) -> None:
    surface = story[base + toks[m.lo].idx: base + toks[m.hi - 1].idx + len(toks[m.hi - 1])]
    if m.kind == "name":
        c = res.find(m) or res.add(m, surface)
        m.refs = [c.name] if c.name not in subjects else []
    elif m.kind == "noun":  # "a friend" first met here: an extra; "the old man": one of the cast
        c = res.find(m) or res.add(m, surface[0].lower() + surface[1:],
                                   extra=m.word.split()[0] not in ("the", "this", "that"))
        m.refs = [c.name] if not c.extra and c.name not in subjects else []
    elif m.kind == "pronoun":
        m.refs = res.pronoun(m.gender, subjects, subject=False)
        m.unresolved = not m.refs
    elif m.kind in ("group", "each_other"):
        m.refs = [n for n in res.group(subjects) if n not in subjects] if m.kind == "group" else []
    elif m.kind == "counted":  # "waves at the two friends": a group met before; people not of the cast else
        m.refs = [n for n in res.counted(m, subject=False) if n not in subjects]
    elif m.kind == "one_of":
        m.refs = [n for n in res.group(subjects) if n not in subjects][:1]
    elif m.kind == "other":
        m.refs = res.other(subjects)
        m.unresolved = not m.refs
    for n in m.refs:
        c = res.by_name(n)
        if m.kind not in ("name", "noun") and m.word not in c.mentions:
            c.mentions.append(m.word)


def _lemma(t: Token) -> str:
    """The verb's lemma, read off its form where the tagger took it for a noun ("waves")."""
    low = t.lower_
    for suffix, rep in (("ies", "y"), ("es", ""), ("s", "")):
        if low.endswith(suffix) and low[: -len(suffix)] + rep in _TIE_LEMMAS:
            return low[: -len(suffix)] + rep
    if low.endswith("es") and low[:-1] in _TIE_LEMMAS:
        return low[:-1]
    return t.lemma_.lower()


_TIE_LEMMAS = MOVE_LEMMAS | FOLLOW_LEMMAS | MEET_LEMMAS | WAIT_LEMMAS


def _clause(story: str, base: int, toks: list[Token], a: int, b: int, subject: tuple[int, int],
            subjects: list[str], objects: list[_Mention], places: LocationIndex, sentence: int, index: int,
            errors: list[UnknownCharacter]) -> CastClause:
    """The clause toks[a:b] (its subject's words: toks[subject[0]:subject[1]]) with its
    interactions and the text the reader plans."""
    sub_lo, sub_hi = subject
    drop: set[int] = set(range(a, sub_lo))  # the connective
    inter: list[ClauseInteraction] = []
    replace: dict[int, str] = {}
    words = [t.lower_ for t in toks]
    for m in objects:
        prep_lo = m.lo
        while prep_lo - 1 >= sub_lo and (toks[prep_lo - 1].pos_ == "ADP" or words[prep_lo - 1] in ("up",)):
            prep_lo -= 1
        prep = " ".join(words[prep_lo:m.lo])
        verb = next((j for j in range(prep_lo - 1, sub_lo - 1, -1)
                     if toks[j].pos_ in ("VERB", "NOUN", "AUX") and words[j] not in ("and",)), None)
        lemma = _lemma(toks[verb]) if verb is not None else ""
        at = base + toks[verb if verb is not None else m.lo].idx
        src = story[at: base + toks[m.hi - 1].idx + len(toks[m.hi - 1])]
        if lemma in MEET_LEMMAS:
            kind: InteractionWord = "meet"
        elif m.kind == "each_other":
            kind = "face"  # "they wave at each other": each faces the others
        elif lemma in FOLLOW_LEMMAS:
            kind = "follow"
        elif lemma in WAIT_LEMMAS and prep == "for":
            kind = "wait_for"
        elif lemma in MOVE_LEMMAS and (prep in TO_PREPS or (not prep and lemma in ("approach", "join"))):
            kind = "walk_to"
        elif prep in FACE_PREPS and (prep or verb == m.lo - 1):
            kind = "face"
        elif prep in ("with", "together with", "along with") and lemma in MOVE_LEMMAS and m.refs:
            subjects = subjects + [n for n in m.refs if n not in subjects]  # "walks with Ben": both go
            drop |= set(range(prep_lo, m.hi))
            continue
        else:
            continue  # "on a Saturday", "with Ben": no tie the planner acts on; the words stay
        if m.unresolved:
            errors.append(UnknownCharacter(story[base + toks[m.lo].idx: base + toks[m.hi - 1].idx
                                                 + len(toks[m.hi - 1])], [], "story"))
        if not m.refs and m.kind != "each_other":
            continue  # "a friend": not one of the cast; the words stay for the reader
        if kind in ("meet", "follow", "walk_to", "wait_for") and verb is not None:
            # the whole verb phrase is this module's to plan: up to the next 'and' / ',' / 'then'
            end = m.hi
            while end < b and words[end] not in ("and", ",", "then", "while", "."):
                end += 1
            place = _place(places, toks, m.hi, end)
            drop |= set(range(verb, end))
            if end < b and words[end] in ("and", ","):
                drop.add(end)
            inter.append(ClauseInteraction(kind, list(m.refs), at, place, src))
        else:
            drop |= set(range(prep_lo, m.hi))
            if verb is not None and lemma in GESTURE_FOR:
                replace[verb] = GESTURE_FOR[lemma]
            inter.append(ClauseInteraction("face", list(m.refs), at, None, src))
    # "they meet at the gate", "Anna and Ben meet": a meeting of the subjects themselves
    for j in range(sub_lo, b):
        if j not in drop and _lemma(toks[j]) in MEET_LEMMAS and len(subjects) >= 2 and toks[j].pos_ != "ADP":
            end = j + 1
            while end < b and words[end] not in ("and", ",", "then", "while", "."):
                end += 1
            place = _place(places, toks, j + 1, end)
            src = story[base + toks[j].idx: base + toks[end - 1].idx + len(toks[end - 1])]
            drop |= set(range(j, end))
            if end < b and words[end] in ("and", ","):
                drop.add(end)
            inter.append(ClauseInteraction("meet", [], base + toks[j].idx, place, src))
    if len(subjects) > 1 and sub_lo < min(sub_hi, b):  # "Anna and Ben walk": the reader reads one subject
        drop |= set(range(sub_lo + 1, sub_hi))
        replace[sub_lo] = "They"
    text, chunks = _kept_text(story, base, toks, a, b, drop, replace)
    predicate = _kept_text(story, base, toks, sub_hi, b, drop, replace)[0] if sub_hi > sub_lo else ""
    if (sub_hi > sub_lo and not predicate.strip()) or text.lower() in _SUBJECT_ONLY:
        text = ""  # nothing left for the reader once the subject and the ties are taken out
    return CastClause(index, sentence, subjects, _span(story, base, toks, a, b), text, chunks, interactions=inter,
                      predicate=predicate)


_SUBJECT_ONLY = frozenset({"they", "both", "both of them", "then they", "then", "and"})


def _span(story: str, base: int, toks: list[Token], a: int, b: int) -> tuple[int, int]:
    return base + toks[a].idx, base + toks[b - 1].idx + len(toks[b - 1])


_POSSESSIVE = re.compile(r"'s\b", re.IGNORECASE)


def _place_names(index: LocationIndex, text: str) -> list[tuple[str, int, int]]:
    """index.named_spans of `text` with a possessive read as its noun, as the parse splits it
    ("meet at the fountain's edge": the fountain); the offsets are `text`'s."""
    return index.named_spans(_POSSESSIVE.sub("  ", text))


def _located(doc: Doc, index: LocationIndex) -> list[bool]:
    """Per token of `doc`: True when it is part of a location name the text says (never read
    as a person or a verb: "the old bench", "the swings")."""
    located = [False] * len(doc)
    for _, a, b in _place_names(index, doc.text):
        span = doc.char_span(a, b, alignment_mode="expand")  # every token the name's characters touch
        if span is not None:
            located[span.start:span.end] = [True] * len(span)
    return located


def _place(places: LocationIndex, toks: list[Token], lo: int, hi: int) -> str | None:
    """The first location name that toks[lo:hi] say, if any."""
    if lo >= hi:
        return None
    base = toks[lo].idx
    hits = _place_names(places, toks[0].doc.text[base:toks[hi - 1].idx + len(toks[hi - 1])])
    return hits[0][0] if hits else None


def _kept_text(story: str, base: int, toks: list[Token], a: int, b: int, drop: set[int],
               replace: dict[int, str]) -> tuple[str, list[tuple[int, int, int]]]:
    """The words of toks[a:b] not dropped, with the story offsets of each kept run."""
    text = ""
    chunks: list[tuple[int, int, int]] = []
    for j in range(a, b):
        if j in drop or toks[j].pos_ == "PUNCT" and j == b - 1:
            continue
        word = replace.get(j, toks[j].text)
        if text and (toks[j].idx > toks[j - 1].idx + len(toks[j - 1]) or j - 1 in drop):
            text += " "
        if j in replace:
            chunks.append((len(text), base + toks[j].idx, 0))
        else:
            chunks.append((len(text), base + toks[j].idx, len(word)))
        text += word
    while text and not any(ch.isalnum() for ch in text.split()[-1]):
        text = text[: text.rstrip().rfind(" ")] if " " in text.strip() else ""
    return text.strip(), chunks
