"""A parsed sentence's verbs and the words that hang from them (spaCy Doc, Token.dep_, lemma_).

Each verb owns the words whose nearest verb above it in the dependency tree is that verb
(`VerbPhrase.own`); what a motion is (a direction, a side, "in place", a speed word, "at the
same time") is read from those words and their dependencies, with the words themselves
declared in motion_grammar.py. Words are matched by lemma and dependency, never by substring:
"the ice cream stand" is a noun, "stands" a verb; "his right hand" is no direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain.lexicon import MANNER_WORDS

if TYPE_CHECKING:
    from spacy.tokens import Span, Token

    from services.scheduler.domain.parsed_text import ParsedText

_JOINERS = ("and", "then", ",")


@dataclass
class VerbPhrase:
    token: Token
    lemma: str
    own: list[Token]  # the words whose nearest verb above is this one (itself included)
    at: int = -1  # character where its words begin: the verb's, or a gapped part's first word

    def __post_init__(self) -> None:
        if self.at < 0:
            self.at = self.token.idx

    @classmethod
    def of(cls, t: Token) -> VerbPhrase:
        """The verb alone (for questions about the verb, its subject and objects)."""
        return cls(t, lemma(t), [t])


# ---------------------------------------------------------------------- the verbs of a sentence
def verb_phrases(sent: Span, in_quantity: set[int]) -> list[VerbPhrase]:
    """The sentence's verbs in text order, each with its own words (a word of a quantity,
    "2.0 m", is never a verb)."""
    heads = [t for t in sent if t.i not in in_quantity and is_verb(t)]
    # "starts walking", "keeps running": the catenative verb gives way to the verb it takes
    heads = [t for t in heads if not (t.lemma_.lower() in mg.CATENATIVE_VERBS and any(
        c.dep_ in ("xcomp", "ccomp") and c.i in {h.i for h in heads} for c in t.children))]
    keep = {t.i for t in heads}
    owners: dict[int, list[Token]] = {t.i: [] for t in heads}
    for t in sent:
        u = t
        while u.i not in keep and u.head.i != u.i:  # up to the root (spaCy Tokens are views: compare indices)
            if u.lower_ in mg.DIRECTION_WORDS and u.head.i in keep and u.i > u.head.i:
                # a direction hung on a verb belongs to the verb just before it: the small model
                # hangs "left" of "walks 3 m and turns left" on "walks"
                u = max((h for h in heads if h.i < u.i), key=lambda h: h.i)
                break
            u = u.head
        if u.i in keep:
            owners[u.i].append(t)
        elif heads:  # words above every verb (a catenative, "then"): the first verb's
            owners[heads[0].i].append(t)
    return [VerbPhrase(t, lemma(t), sorted(owners[t.i], key=lambda x: x.i)) for t in heads]


def verb_before(verbs: list[VerbPhrase], char: int) -> VerbPhrase | None:
    before = [v for v in verbs if v.at <= char]
    return before[-1] if before else (verbs[0] if verbs else None)


def gapped(v: VerbPhrase, distances: list[tuple[int, int]]) -> list[VerbPhrase]:
    """A movement verb whose words go on, after "and", "then" or a comma, with a direction or
    distance of their own and no verb ("walks 3 m to the right and then 3 m to the left",
    "walks backward, then forward"): one move per part, each read with the verb. `distances`:
    the character spans of the sentence's distances and step counts."""
    if move_lemma(v) is None or {t.lower_ for t in v.own} & mg.DIAGONAL_WORDS:
        return [v]  # "diagonally forward and to the left": one direction

    def argument(part: list[Token]) -> bool:
        lo, hi = part[0].idx, part[-1].idx + len(part[-1])
        return any(t.lower_ in mg.DIRECTION_WORDS and not _of_body_part(t) for t in part) or any(
            lo <= a < hi for a, _ in distances)

    parts: list[list[Token]] = [[]]
    for t in v.own:
        if t.i > v.token.i and (t.lower_ in _JOINERS or t.dep_ == "cc"):
            if parts[-1] and parts[-1][-1].lower_ not in _JOINERS:
                parts.append([])
        parts[-1].append(t)
    out: list[list[Token]] = []
    for part in parts:
        words = [t for t in part if t.lower_ not in _JOINERS]
        if out and words and argument(words) and argument(out[-1]) and v.token not in part:
            out.append(part)
        elif out:
            out[-1] += part
        else:
            out.append(part)
    if len(out) == 1:
        return [v]
    first = VerbPhrase(v.token, v.lemma, out[0])
    rest = [VerbPhrase(v.token, v.lemma, [v.token, *[t for t in p if t.lower_ not in _JOINERS]],
                       at=next(t.idx for t in p if t.lower_ not in _JOINERS))
            for p in out[1:]]
    return [first, *rest]


# ---------------------------------------------------------------------- one word
def lemma(t: Token) -> str:
    """The verb's lemma; a form the grammar declares wins over the model's ("jogs" -> jog)."""
    word = t.lower_
    for table in (mg.LOCOMOTION_FORMS, mg.GESTURE_FORMS, mg.IDLE_FORMS):
        if word in table:
            return table[word]
    return t.lemma_.lower()


def _declared_verb_form(t: Token) -> bool:
    return t.lower_ in mg.LOCOMOTION_FORMS or t.lower_ in mg.GESTURE_FORMS or t.lower_ in mg.IDLE_FORMS


def is_verb(t: Token) -> bool:
    if t.lower_ in MANNER_WORDS:
        return False  # "Exhausted, she walks": how she walks, not a verb of hers
    if t.dep_ in ("amod", "compound", "det"):
        return False  # a word modifying a noun: "the punching bag", "a walking stick"
    if t.dep_ in ("aux", "auxpass", "pobj") and t.pos_ != "VERB":
        return False
    if t.pos_ == "VERB":
        if t.dep_ == "amod" or (t.dep_ == "pcomp" and t.lemma_ in ("start", "begin")):
            return False  # "where it started"
        return t.lower_ not in ("left",) or t.dep_ in ("ROOT", "conj")
    if t.pos_ in ("NOUN", "PROPN") and _declared_verb_form(t) and t.i > t.sent.start:
        before = t.doc[t.i - 1]
        if before.lower_ in mg.SIMULTANEOUS_ADVERBS and not any(c.dep_ in ("det", "poss") for c in t.children):
            # "walks forward and simultaneously waves": the model reads 'waves' as the walk's object
            return True
    if t.pos_ == "NOUN" and _verb_shaped_noun(t):
        return True
    # the small model's nouns that are verbs here ("he jogs", "squats"): a known verb form at
    # the root of its clause
    if t.dep_ not in ("ROOT", "conj") or t.pos_ not in ("NOUN", "PROPN", "ADJ"):
        return False
    if _declared_verb_form(t):
        return True
    # "... and turns left", "... and stands": an inflected form of a turning or standing verb
    return t.lemma_.lower() in mg.TURN_VERBS | mg.STANCE_VERBS and t.lower_ != t.lemma_.lower() and \
        t.lower_.endswith(("s", "ing", "ed"))


def _verb_shaped_noun(t: Token) -> bool:
    """A noun the small model put where only a verb can be ("he kneels and prays": 'kneels' the
    root with a subject of its own, 'prays' conjoined to it), with no determiner, possessive or
    auxiliary of a noun phrase or a copula."""
    if any(c.dep_ in ("det", "poss", "aux", "cop", "amod", "compound") for c in t.children):
        return False
    if t.dep_ == "ROOT":
        return any(c.dep_ == "nsubj" for c in t.children)
    return t.dep_ == "conj" and t.tag_ == "NNS" and t.head.dep_ == "ROOT" and is_verb(t.head)


def _of_body_part(t: Token) -> bool:
    """"his right hand", "the left leg": a side of the body, not a direction."""
    return t.dep_ == "amod" and t.head.lower_ in mg.BODY_PARTS


# ---------------------------------------------------------------------- the verb's dependents
def the_character(v: VerbPhrase, protagonist: str | None = None) -> bool:
    """Whether the verb's subject is the character: a person word, a pronoun, a name, the noun
    the story introduced its character with (`protagonist`: "The fighter walks ... the fighter
    kicks"), or none stated (shared with the verb it is conjoined to)."""
    t = v.token
    for _ in range(4):
        # a "subject" after its verb is the small model's misparse of an object ("does some swordplay")
        subj = next((c for c in t.children if c.dep_ in ("nsubj", "nsubjpass") and c.i < t.i), None)
        if subj is not None:
            return subj.pos_ in ("PRON", "PROPN") or subj.lemma_.lower() in mg.PERSON_NOUNS or (
                protagonist is not None and subj.lower_ == protagonist)
        if t.dep_ not in ("conj", "advcl", "xcomp") or t.head.i == t.i:
            return True
        t = t.head
    return True


def object_of(v: VerbPhrase) -> Token | None:
    """The verb's object noun; of several (a hyphenated "u-turn" parsed as 'u', '-', 'turn'), the
    last, the head of the noun phrase."""
    objs = [c for c in v.token.children if c.dep_ in ("dobj", "attr", "npadvmod") and c.pos_ in ("NOUN", "PROPN")]
    return objs[-1] if objs else None


def object_lemma(v: VerbPhrase) -> str | None:
    o = object_of(v)
    return None if o is None else o.lemma_.lower()


def move_lemma(v: VerbPhrase) -> str | None:
    """The locomotion lemma of a verb: its own, or a light verb's object ("takes three steps")."""
    if v.lemma in mg.LOCOMOTION_VERBS and v.lemma not in mg.NOT_RELATIVE_MOVES:
        return v.lemma
    if v.lemma in mg.LIGHT_VERBS and object_lemma(v) in mg.MOVE_OBJECTS:
        return mg.MOVE_OBJECTS[object_lemma(v)]  # type: ignore[index]
    if v.lemma in mg.CIRCLE_WORDS:
        return "walk"
    return None


def side(v: VerbPhrase) -> str | None:
    """'left' / 'right' when the verb's own words say a side as a direction (not "the left hand")."""
    own = {o.i for o in v.own}
    for t in v.own:
        w = t.lower_
        if w in mg.LEFT_WORDS or w in mg.RIGHT_WORDS:
            if t.head.pos_ == "NOUN" and t.dep_ == "amod" and t.head.lower_ not in mg.SIDE_NOUNS:
                continue  # "the left hand"
            if any(a.lower_ == "with" for a in t.ancestors if a.i in own):
                continue  # "with the right (leg)"
            return "left" if w in mg.LEFT_WORDS else "right"
    return None


def direction(v: VerbPhrase, wset: set[str]) -> float | None:
    """Travel direction from the facing, degrees (+ = left), or None when the words say none."""
    s = side(v)
    fwd = bool(wset & mg.FORWARD_WORDS)
    back = bool(wset & mg.BACKWARD_WORDS) or ("back" in wset and v.lemma in mg.BACK_STEP_VERBS)
    if wset & mg.DIAGONAL_WORDS:
        lat = -45.0 if s == "right" else 45.0
        return 180.0 - lat if back else lat
    if s is not None or wset & mg.SIDE_WORDS or v.lemma == "sidestep":
        return -90.0 if s == "right" else 90.0
    if back:
        return 180.0
    if fwd:
        return 0.0
    return None


def in_place(v: VerbPhrase) -> bool:
    """"in place", "on the spot" (the noun and its preposition), "where he is"."""
    for t in v.own:
        if t.lower_ in mg.IN_PLACE and t.dep_ == "pobj" and t.head.lower_ in mg.IN_PLACE[t.lower_]:
            return True
        if t.lower_ == "where" and t.head.lemma_ == "be":
            return True
    return False


def counter_clockwise(words: list[Token]) -> bool:
    """"counterclockwise", "anti-clockwise", "counter clockwise" (the tokenizer splits the last two)."""
    for k, t in enumerate(words):
        if t.lower_ in mg.COUNTER_WORDS:
            return True
        if t.lower_ in mg.CLOCKWISE_WORDS and k > 0:
            before = [u.lower_ for u in words[max(0, k - 2):k] if u.lower_ != "-"]
            if before and before[-1] in mg.COUNTER_PREFIXES:
                return True
    return False


def speed_factor(v: VerbPhrase) -> float:
    """The factor of the verb's speed words on its gait's steady speed: "slowly", "very quickly"
    (the intensifier a modifier of the word), "at a normal pace" (the noun and its modifier),
    "in a hurry"; 1.0 when none."""
    for t in v.own:
        w = t.lower_
        if w in mg.VERY_SPEED and any(c.lower_ in mg.INTENSIFIERS for c in t.children):
            return mg.VERY_SPEED[w]
        if w in mg.PACE_NOUNS and any(c.lower_ in mg.NORMAL_PACE for c in t.children):
            return 1.0
        if w in mg.SPEED_WORDS and (w != "hurry" or t.dep_ == "pobj"):
            return mg.SPEED_WORDS[w]
    return 1.0


def both_sides(v: VerbPhrase) -> bool:
    """"with the left leg and then with the right": both sides named under 'with'."""
    sides = {t.lower_ for t in v.own if t.lower_ in ("left", "right")
             and any(a.lower_ == "with" for a in t.ancestors)}
    return sides == {"left", "right"}


def says_same_time(words: list[Token]) -> bool:
    """"simultaneously", "at the same time" (the noun 'time' with its modifier 'same')."""
    noun, modifier = mg.SAME_TIME
    return any(t.lower_ in mg.SIMULTANEOUS_ADVERBS or (
        t.lower_ == noun and any(c.lower_ == modifier for c in t.children)) for t in words)


def negated(v: VerbPhrase) -> bool:
    """"does not wave", "never bows", "without stopping", "instead of running": a motion the
    story says does not happen."""
    t = v.token
    if any(c.dep_ == "neg" for c in t.children):
        return True
    head = t.head
    if t.dep_ in ("pcomp", "pobj") and head.lower_ == "without":
        return True
    return t.dep_ in ("pcomp", "pobj") and head.lower_ == "of" and any(c.lower_ == "instead" for c in head.children)


def is_simultaneous(v: VerbPhrase) -> bool:
    """"while waving", "as he walks", a participle ("walks forward waving his hand"), or "... and
    waves at the same time / simultaneously", the phrase on either verb of the pair or right
    before this one ("and simultaneously waves")."""
    t = v.token
    if t.dep_ == "advcl" and any(c.dep_ == "mark" and c.lower_ in mg.WHILE_MARKS for c in t.children):
        return True
    if t.dep_ == "advcl" and t.tag_ == "VBG" and not any(c.dep_ == "mark" for c in t.children):
        return True  # "walks forward waving his hand", "walking forward, he waves": at the same time
    scope = list(t.head.subtree) if t.dep_ == "conj" else list(v.own)
    if t.i > t.sent.start:
        scope.append(t.doc[t.i - 1])
    return says_same_time(scope)


def phrase(v: VerbPhrase, parsed: ParsedText) -> str:
    """An open action's phrase: the verb's lemma and its objects and particles ("clap both hands
    together", "squat deeply"), at most six words, numbers and counts left out. A word the parse
    read in place of the story's (a place name, a subject) is said as the story says it."""
    said = parsed.said(v.token)
    words = [v.lemma if said == v.token.text else said.lower()]
    for t in v.own:
        if t.i <= v.token.i:
            continue
        if t.dep_ in ("cc", "conj", "advcl"):
            break  # "juggles and jumps": the next verb's words
        if t.dep_ in ("punct", "mark", "nummod") or t.like_num or t.lower_ in (
                "times", "time", "twice", "once", "thrice", "then", "again", "and", "for", "seconds"):
            continue
        if t.pos_ == "VERB":
            break
        said = parsed.said(t)
        if not said:
            continue
        words.append(t.lower_ if said == t.text else said.lower())
        if len(words) >= 6:
            break
    return " ".join(words)
