"""The grammar of motion relative to the character, read from a parsed sentence (spaCy Doc).

"a person walks 2 m forward", "takes three steps backward and then turns left", "jogs at
2 m/s", "turns around in place", "walks in a circle clockwise", "stands still for 5 s",
"claps twice while standing", "kicks with the left leg and then with the right", "does it
again": each verb of the sentence with the words that hang from it in the dependency tree
(its own words: those whose nearest verb above is it) becomes Steps:

    move verb (lexicon.MOVE_VERBS; "takes N steps")  -> 'relative' (direction from forward,
        backward, left, right, sideways, diagonally; distance in metres or steps; speed in
        m/s or words), 'circle', 'wander' ("walks around"), or back to the start
    turn verb (turn, rotate, spin, pivot)            -> 'turn' (left, right, around, by N deg)
    standing verb (stand, wait, pause, stop, ...)    -> 'stand' (no travel)
    gesture verb (lexicon.ACTION_VERBS)              -> 'action' (gestures.gesture)
    again / repeat                                   -> the previous verb's steps once more
    any other verb                                   -> an open action (open_vocabulary.py):
        a caption at or above the similarity floor, or a warning naming the nearest ones

Counts ("twice", "4 times", "several times") repeat a verb's steps, each a step of its own.
Words are matched by lemma and dependency, never by substring: "the ice cream stand" is a
noun (a place, read by the rules parser), "stands" a verb. The small English model tags
"a person waves" as a noun compound; the sentence is parsed with such subjects read as "he"
(character offsets mapped back), which it parses right.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain.errors import InvalidDuration, InvalidRequest
from services.scheduler.domain.gestures import gesture
from services.scheduler.domain.open_vocabulary import NOT_ACTIONS, OPEN
from services.scheduler.domain.quantities import Quantity, number_value, quantities
from services.scheduler.domain.steps import Step

if TYPE_CHECKING:
    from spacy.tokens import Span, Token

BODY_PARTS = frozenset({"arm", "arms", "hand", "hands", "leg", "legs", "foot", "feet", "head", "knee",
                        "knees", "finger", "fingers", "shoulder", "shoulders", "hip", "hips", "body", "torso"})
TURN_LEMMAS = frozenset({"turn", "rotate", "spin", "pivot", "twirl", "swivel"})
STAND_LEMMAS = frozenset({"stand", "wait", "pause", "rest", "stay", "remain", "idle", "freeze",
                          "stop", "halt", "linger", "loiter", "hold"})
REPEAT_LEMMAS = frozenset({"repeat", "redo"})
# the objects of a light verb that the grammar reads ("takes three steps", "makes a u-turn");
# another ("does a handstand") is a motion of its own, matched to the captions or named
LIGHT_OBJECTS = frozenset({"step", "pace", "stride", "walk", "jog", "run", "sidestep", "turn", "u-turn", "spin",
                           "circle", "lap", "break", "rest", "pause", "it", "that", "this", "same", "motion",
                           "movement", "thing"})
LIGHT_VERBS = frozenset({"take", "make", "do", "perform", "execute", "give", "have"})
# verbs that take another verb: "starts walking", "keeps running", "tries to jump"
CATENATIVE = frozenset({"start", "begin", "keep", "continue", "try", "go", "proceed", "decide",
                        "want", "attempt", "finish", "stop", "resume", "like", "love", "need"})
# verbs that only describe ("is happy", "looks tired", "seems"): no motion, not open actions
DESCRIBING = frozenset({"be", "have", "seem", "look", "feel", "appear", "become", "get", "see",
                        "hear", "think", "know", "want", "need", "like", "love", "hope", "notice",
                        "let", "say", "tell", "start", "begin", "keep", "try", "use", "finish",
                        "decide", "attempt", "resume", "can", "will", "would", "could", "should"})
# verbs of a story's narration, not of motion ("decides to spend a few hours", "brings water")
NARRATIVE = frozenset({"spend", "bring", "carry", "decide", "plan", "read", "watch",
                       "listen", "wonder", "smell", "greet", "meet", "arrive", "leave", "pass",
                       "glide", "grow", "shine", "sparkle", "blow", "cover", "wear", "hold", "contain"})
PERSON_NOUNS = frozenset({"person", "man", "woman", "boy", "girl", "human", "character", "figure", "guy",
                          "lady", "gentleman", "child", "kid", "individual", "actor", "subject", "dancer",
                          "player", "adult", "someone", "somebody", "he", "she", "they", "i", "we", "you"})
FORWARD_WORDS = frozenset({"forward", "forwards", "ahead", "onward", "onwards", "straight"})
BACKWARD_WORDS = frozenset({"backward", "backwards", "reverse", "backwardly"})
SIDE_WORDS = frozenset({"sideways", "sidewards", "sideway", "laterally"})
DIAGONAL_WORDS = frozenset({"diagonally", "diagonal"})
DIRECTION_WORDS = FORWARD_WORDS | BACKWARD_WORDS | SIDE_WORDS | frozenset(
    {"left", "right", "leftward", "leftwards", "rightward", "rightwards", "back", "around"})
IN_PLACE = (("in", "place"), ("on", "the", "spot"), ("on", "spot"), ("where", "he", "is"))
CLOCKWISE = frozenset({"clockwise"})
COUNTER = frozenset({"counterclockwise", "anticlockwise", "counter-clockwise", "anti-clockwise"})
# speed words -> factor on the gait's steady speed (lexicon.MANNER_SPEED holds the rest)
SPEED_WORDS: tuple[tuple[re.Pattern[str], float], ...] = (
    (re.compile(r"\bvery slowly\b"), 0.55),
    (re.compile(r"\b(briskly|brisk)\b"), 1.25),
    (re.compile(r"\b(at a |with a )?(normal|regular|steady|moderate|usual|average) (pace|speed)\b"), 1.0),
    (re.compile(r"\b(leisurely|casually)\b"), 0.8),
    (re.compile(r"\bvery (quickly|fast)\b"), 1.45),
)
_SUBJECT = re.compile(
    r"\b(?:a|an|the|this|that|one|some)\s+(?:(?:young|old|elderly|tall|short|little|small|big|"
    r"happy|sad|tired|angry|proud|shy|nervous|strong|older|younger|middle-aged)\s+)?"
    r"(?:person|man|woman|boy|girl|human|character|figure|guy|lady|gentleman|child|kid|"
    r"individual|actor|subject|dancer|player|someone|adult)\b|\b(?:someone|somebody|they)\b",
    re.IGNORECASE)
STOP_S = 1.0  # "... and stops": the halt held this long, seconds


@dataclass(frozen=True)
class MotionLimits:
    """What a clause may ask for (a 422 naming the words beyond them)."""

    max_step_s: float  # one step's duration, seconds
    max_distance_m: float = 1000.0  # one relative move, metres
    max_steps: float = 1000.0  # one relative move, steps
    max_speed_mps: float = 12.0  # a stated speed, m/s
    max_repeats: int = 50  # "N times"
    max_turn_deg: float = 3600.0  # a stated turn, degrees


@dataclass
class ParsedText:
    """A text parsed for the grammar: the Doc of `parse_text` and the map back to the story."""

    story: str
    parse_text: str
    doc: object  # spacy Doc (typed loosely: spaCy is imported lazily)
    to_story: list[int]  # parse_text character index -> story character index (len + 1 entries)

    def span(self, start: int, end: int) -> tuple[int, int]:
        return self.to_story[start], self.to_story[end]


def prepare_many(stories: list[str], parse_many) -> list[ParsedText]:  # noqa: ANN001 - list[str] -> list[Doc]
    """Parse texts in one batch, each once, its subject noun phrases read as "he" (see the module doc)."""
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


@dataclass
class _Verb:
    token: Token
    lemma: str
    own: list[Token]  # the words whose nearest verb above is this one (itself included)
    at: int = -1  # character where its words begin: the verb's, or a gapped part's first word

    def __post_init__(self) -> None:
        if self.at < 0:
            self.at = self.token.idx


class MotionGrammar:
    """Steps of the sentences that speak of motion relative to the character."""

    def __init__(self, limits: MotionLimits, open_forms: Mapping[str, str] | None = None,
                 protagonist: str | None = None) -> None:
        self.limits = limits
        self.open_forms = open_forms
        self.protagonist = protagonist  # the story's character as its first sentence names it ("fighter")

    # ------------------------------------------------------------------ which sentences
    @staticmethod
    def speaks_relative(sent: Span) -> bool:
        """Whether a sentence uses the relative grammar's words: directions, turns, standing,
        quantities of distance, speed, angle or count, circles, repeats, "in place"."""
        lemmas = {t.lemma_.lower() for t in sent}
        words = {t.lower_ for t in sent}
        if words & (FORWARD_WORDS | BACKWARD_WORDS | SIDE_WORDS | DIAGONAL_WORDS | CLOCKWISE | COUNTER):
            return True
        if lemmas & (TURN_LEMMAS | STAND_LEMMAS | REPEAT_LEMMAS | {"circle", "again", "sidestep"}):
            return True
        if words & {"place", "spot", "twice", "thrice", "times", "steps", "step", "jog",
                    "jogs", "jogging", "while", "whilst", "simultaneously"} or "same time" in sent.text.lower():
            return True
        if any(t.lower_ in ("left", "right") and not (t.dep_ == "amod" and t.head.lower_ in BODY_PARTS)
               for t in sent):
            return True  # a side as a direction, not "his right hand"
        return any(q.kind != "time" for q in quantities(sent.text))

    def names_unknown_motion(self, sent: Span) -> bool:
        """Whether the character does something no lexicon verb names ("picks up a box",
        "crouches"): the grammar then reads the sentence, so that the motion is named."""
        for t in sent:
            if not _is_verb(t):
                continue
            v = _Verb(t, _lemma(t), [t])
            lemma = v.lemma
            obj = _object_lemma(v)
            light = lemma in LIGHT_VERBS and (obj is None or obj in lx.ACTION_VERBS or obj in LIGHT_OBJECTS)
            known = (_move_lemma(v) is not None or lemma in lx.ACTION_VERBS or lemma in TURN_LEMMAS
                     or lemma in STAND_LEMMAS or lemma in REPEAT_LEMMAS or light)
            if not known and lemma not in DESCRIBING and lemma not in NARRATIVE \
                    and _the_character(v, self.protagonist) and lemma not in {b.removesuffix("s") for b in NOT_ACTIONS}:
                return True
        return False

    def about_someone_else(self, sent: Span) -> bool:
        """Whether every verb of the sentence has a subject that is not the character ("The
        crowd cheers.", "The friend waves back."): nothing of the character's to plan."""
        verbs = [t for t in sent if _is_verb(t)]
        return bool(verbs) and not any(_the_character(_Verb(t, _lemma(t), [t]), self.protagonist) for t in verbs)

    # ------------------------------------------------------------------ one sentence
    def sentence_steps(self, sent: Span, parsed: ParsedText, max_s: float,
                       placed: Callable[[str], list[Step] | None] | None = None) -> tuple[list[Step], list[str]]:
        """The Steps of one sentence, in the order performed, and its warnings. `placed` reads
        the words of a verb that name a scene place (the rules parser grounds places): its
        Steps, or None when the words name none."""
        warnings: list[str] = []
        qs = quantities(sent.text)
        base = sent.start_char
        in_quantity = {t.i for t in sent for q in qs if q.start + base <= t.idx < q.end + base}
        chars = [(q.start + base, q.end + base) for q in qs if q.kind in ("distance", "steps")]
        verbs = [u for v in _verbs(sent, in_quantity) for u in _gapped(v, chars)]
        style = _style(sent.text, parsed, base)
        groups: list[list[Step]] = []
        pending_while: _Verb | None = None  # "while running, he waves": the while-clause came first
        for v in verbs:
            # a quantity's words count where the quantity belongs (own_q), not where the parse hangs them
            ends = [t for t in v.own if t.dep_ not in ("punct", "cc") and t.lower_ != "then" and t.i not in in_quantity
                    and not t.is_space or t.i == v.token.i]
            # a quantity belongs to the verb before it ("takes two steps left and waves twice"):
            # the small model often hangs "twice" on the wrong verb
            own_q = [q for q in qs if _verb_before(verbs, q.start + base) is v]
            first = min([t.idx for t in ends] + [q.start + base for q in own_q])
            last = max([t.idx + len(t) for t in ends] + [q.end + base for q in own_q])
            span = parsed.span(first, last)
            source = parsed.story[span[0]:span[1]]
            got = placed(source) if placed is not None and _the_character(v, self.protagonist) else None
            if got:  # "walks to the window (while waving)": the place grounded by the rules
                here = [replace(st, span=span) for st in got]
                if groups and all(st.kind == "turn" for st in groups[-1]) and got[0].kind == "locomotion":
                    # "turns around and walks back to the gate": the path turns the character, and
                    # the walk came from the turn's words too
                    turned = groups.pop()[0].span
                    if turned is not None:
                        here[0] = replace(here[0], span=(min(turned[0], span[0]), span[1]))
                steps: list[Step] | None = here
            else:
                steps = self._verb_steps(v, own_q, style, source, span, groups, warnings, max_s)
            if steps is None:
                continue
            if steps and v.at != v.token.idx and groups:  # a gapped part: as long as the part it goes on from
                steps = [_as_long_as(st, groups[-1][-1]) for st in steps]
            after_while = pending_while is not None and pending_while.token.head.i == v.token.i
            if (_is_while(v) or after_while) and steps and groups:
                layered = layer_steps(groups[-1], steps)
                if layered is not None:  # "waves while walking", "walks while waving": one layered move
                    groups[-1] = layered
                    pending_while = None
                    continue
            pending_while = v if _is_while(v) and steps else None
            groups.append(steps)
        return [s for g in groups for s in g], warnings

    def _verb_steps(self, v: _Verb, qs: list[Quantity], style: str | None, source: str,
                    span: tuple[int, int], groups: list[list[Step]], warnings: list[str],
                    max_s: float) -> list[Step] | None:
        words = [t.lower_ for t in v.own]
        wset = set(words)
        lemma = v.lemma
        if not _the_character(v, self.protagonist):
            return None  # "the birds are singing": not the character's motion
        known = (lemma in TURN_LEMMAS | STAND_LEMMAS | REPEAT_LEMMAS or lemma in lx.ACTION_VERBS
                 or _object_lemma(v) in lx.ACTION_VERBS
                 or _move_lemma(v) is not None or (lemma in LIGHT_VERBS and "again" in wset)
                 or (lemma in LIGHT_VERBS and (_object_lemma(v) in LIGHT_OBJECTS
                                               or any(q.kind == "angle" for q in qs))))
        if not known and (lemma in DESCRIBING or lemma in NARRATIVE
                          or lemma in {b.removesuffix("s") for b in NOT_ACTIONS}):
            return None
        if not known and self.open_forms is None:
            warnings.append(f"'{source}' left out: '{_phrase(v)}' is no motion the built-in vocabulary "
                            "knows (no database captions to compare it with).")
            return None
        count = self._count(qs)
        duration = self._duration(qs, max_s)
        if _is_while(v) and lemma in STAND_LEMMAS:
            return None  # "claps while standing": the action is performed standing
        if lemma in REPEAT_LEMMAS or (lemma in LIGHT_VERBS and "again" in wset and not _object(v)):
            if not groups:
                warnings.append(f"'{source}': nothing before it to repeat; left out.")
                return []
            # "does it again": the previous motion once more (its last repetition), `count` times
            return [replace(groups[-1][-1], span=span, source=source) for _ in range(count)]
        if "again" in wset and groups and lemma not in LIGHT_VERBS:
            pass  # "walks forward again": a step of its own, as stated
        noun = _object_lemma(v)
        if lemma in LIGHT_VERBS | {"throw", "deliver", "land"} and noun in lx.ACTION_VERBS:
            # "throws three punches", "takes a bow", "gives a wave": the noun's gesture
            lemma = noun
            obj = _object(v)
            num = next((c for c in obj.children if c.dep_ == "nummod"), None) if obj is not None else None
            if num is not None and count == 1:
                n = number_value(num.text)
                if n is not None:
                    count = max(1, int(round(self._check(Quantity("count", n, 0, 0, num.text), n,
                                                          float(self.limits.max_repeats), "repetitions"))))
        if lemma in TURN_LEMMAS or (lemma in LIGHT_VERBS and (_object_lemma(v) in ("turn", "u-turn", "spin")
                                                         or any(q.kind == "angle" for q in qs))):
            return [self._turn(v, wset, qs, style, source, span, duration) for _ in range(count)]
        if lemma in STAND_LEMMAS or (lemma in LIGHT_VERBS and noun in ("rest", "pause", "break")):  # "takes a rest"
            if lemma in ("stop", "halt") and duration is None:
                duration = STOP_S
            return [Step("stand", "stand", style, None, duration, source=source, span=span)
                    for _ in range(count)]
        move = _move_lemma(v)
        obj = _object(v)
        if move is not None and obj is not None and obj.lemma_.lower() in BODY_PARTS and \
                not any(c.dep_ == "nummod" for c in obj.children):
            move = None  # "crosses arms": not a journey ("walks 3 feet" is one)
        if move is not None:
            return self._move(v, move, wset, qs, style, source, span, duration, count, warnings)
        if lemma in lx.ACTION_VERBS:
            after = [t.lower_ for t in v.own if t.i > v.token.i]
            act = gesture(lemma, after, duration)
            sides = _both_sides(v)
            if sides:
                return [Step("action", act, style, None, duration, source=source, span=span)
                        for _ in range(max(count, 2))]
            return [Step("action", act, style, None, duration, source=source, span=span)
                    for _ in range(count)]
        # a motion no rule knows: an open action, matched to the captions or named as missing
        phrase = _phrase(v)
        n = max(count, 2) if _both_sides(v) else count
        return [Step("action", OPEN, style, None, duration, source=source, text=phrase, span=span)
                for _ in range(n)]

    # ------------------------------------------------------------------ kinds
    def _turn(self, v: _Verb, wset: set[str], qs: list[Quantity], style: str | None, source: str,
              span: tuple[int, int], duration: float | None) -> Step:
        angle = next((q for q in qs if q.kind == "angle"), None)
        sign = -1.0 if _side(v) == "right" or wset & CLOCKWISE else 1.0
        if angle is not None:
            deg = self._check(angle, angle.value, self.limits.max_turn_deg, "turn")
        elif wset & {"around", "round", "back"} or "u" in wset or _object_lemma(v) == "u-turn":
            deg = 180.0
        elif v.lemma == "spin" or wset & {"full", "circle", "360"}:
            deg = 360.0
        elif _side(v) is not None:
            deg = 90.0
        else:
            deg = 90.0
        in_place = _in_place(v) or v.lemma in ("spin", "pivot", "twirl", "swivel")
        return Step("turn", "turn", style, None, duration, source=source, span=span,
                    turn_deg=sign * deg, in_place=in_place)

    def _move(self, v: _Verb, lemma: str, wset: set[str], qs: list[Quantity], style: str | None,
              source: str, span: tuple[int, int], duration: float | None, count: int,
              warnings: list[str]) -> list[Step]:
        action, factor = lx.MOVE_VERBS.get(lemma, ("walk", 1.0))
        text = " ".join(t.lower_ for t in v.own)
        for pat, f in (*SPEED_WORDS, *lx.MANNER_SPEED):
            if pat.search(text):
                factor *= f
                break
        speed_q = next((q for q in qs if q.kind == "speed"), None)
        speed = None if speed_q is None else self._check(speed_q, speed_q.value, self.limits.max_speed_mps, "speed")
        dist_q = next((q for q in qs if q.kind in ("distance", "steps")), None)
        distance = steps = None
        if dist_q is not None:
            if dist_q.kind == "distance":
                distance = self._check(dist_q, dist_q.value, self.limits.max_distance_m, "distance")
            else:
                steps = self._check(dist_q, dist_q.value, self.limits.max_steps, "steps")
        elif lemma in ("step", "sidestep") and duration is None:
            steps = 1.0  # "steps back", "takes a step to the left"
        if _in_place(v):  # "jogs in place": no clip travels nowhere; a motion of its own
            return [Step("action", OPEN, style, None, duration, source=source, span=span,
                         text=_phrase(v)) for _ in range(count)]
        back_words = {"back"} & wset
        if back_words and lemma in ("walk", "go", "come", "run", "return", "head", "jog", "move") and \
                not (wset & BACKWARD_WORDS) and steps is None and distance is None:
            return [Step("locomotion", action, style, None, duration, factor, to_start=True, source=source,
                         span=span) for _ in range(count)]
        if lemma == "return":
            return [Step("locomotion", action, style, None, duration, factor, to_start=True, source=source,
                         span=span) for _ in range(count)]
        if "circle" in wset or lemma == "circle" or wset & (CLOCKWISE | COUNTER):
            counter = bool(wset & COUNTER) or re.search(r"\b(counter|anti)\s*-?\s*clockwise", text) is not None
            turn = 360.0 if counter or not wset & CLOCKWISE else -360.0
            return [Step("circle", action, style, None, duration, factor, source=source, span=span,
                         turn_deg=turn, speed_mps=speed) for _ in range(count)]
        direction = _direction(v, wset)
        if direction is None and back_words:
            direction = 180.0  # "walks 5 m back": a stated way back
        if direction is None:
            if "around" in wset or "about" in wset:
                return [Step("wander", action, style, None, duration, factor, source=source, span=span)
                        for _ in range(count)]
            direction = 0.0
        return [Step("relative", action, style, None, duration, factor, source=source, span=span,
                     direction_deg=direction, distance_m=distance, steps=steps, speed_mps=speed)
                for _ in range(count)]

    # ------------------------------------------------------------------ numbers
    def _count(self, qs: list[Quantity]) -> int:
        q = next((q for q in qs if q.kind == "count"), None)
        if q is None:
            return 1
        n = self._check(q, q.value, float(self.limits.max_repeats), "repetitions")
        return max(1, int(round(n)))

    def _duration(self, qs: list[Quantity], max_s: float) -> float | None:
        q = next((q for q in qs if q.kind == "time"), None)
        if q is None:
            return None
        if q.value <= 0:
            raise InvalidDuration(f"Duration must be positive: '{q.text}'.", "story")
        if q.value > max_s:
            raise InvalidDuration(
                f"Duration '{q.text}' ({q.value:g} s) exceeds the limit of {max_s:g} s per step.", "story")
        return q.value

    @staticmethod
    def _check(q: Quantity, value: float, limit: float, what: str) -> float:
        if not value > 0:
            raise InvalidRequest(f"The {what} '{q.text}' must be positive.", "story")
        if value > limit:
            unit = {"distance": " m", "speed": " m/s", "turn": " degrees", "steps": " steps",
                    "repetitions": ""}[what]
            raise InvalidRequest(
                f"The {what} '{q.text}' exceeds the limit of {limit:g}{unit} per step.", "story")
        return value


# ---------------------------------------------------------------------- parse structure
def _verbs(sent: Span, in_quantity: set[int]) -> list[_Verb]:
    """The sentence's verbs in text order, each with its own words (a word of a quantity,
    "2.0 m", is never a verb)."""
    heads: list[Token] = []
    for t in sent:
        if t.i not in in_quantity and _is_verb(t):
            heads.append(t)
    # "starts walking", "keeps running": the catenative verb gives way to the verb it takes
    heads = [t for t in heads if not (t.lemma_.lower() in CATENATIVE and any(
        c.dep_ in ("xcomp", "ccomp") and c.i in {h.i for h in heads} for c in t.children))]
    keep = {t.i for t in heads}
    owners: dict[int, list[Token]] = {t.i: [] for t in heads}
    for t in sent:
        u = t
        while u.i not in keep and u.head.i != u.i:  # up to the root (spaCy Tokens are views: compare indices)
            if u.lower_ in DIRECTION_WORDS and u.head.i in keep and u.i > u.head.i:
                # a direction hung on a verb belongs to the verb just before it: the small model
                # hangs "left" of "walks 3 m and turns left" on "walks"
                u = max((h for h in heads if h.i < u.i), key=lambda h: h.i)
                break
            u = u.head
        if u.i in keep:
            owners[u.i].append(t)
        elif heads:  # words above every verb (a catenative, "then"): the first verb's
            owners[heads[0].i].append(t)
    return [_Verb(t, _lemma(t), sorted(owners[t.i], key=lambda x: x.i)) for t in heads]


def _verb_before(verbs: list[_Verb], char: int) -> _Verb | None:
    before = [v for v in verbs if v.at <= char]
    return before[-1] if before else (verbs[0] if verbs else None)


def _as_long_as(step: Step, before: Step) -> Step:
    """A relative move with no length of its own ("walks 3 m to the right and then to the left",
    "walks backward, then forward") goes as far as the move before it."""
    if step.kind != "relative" or before.kind != "relative" or step.distance_m is not None \
            or step.steps is not None or step.duration_s is not None:
        return step
    if before.distance_m is not None or before.steps is not None:
        return replace(step, distance_m=before.distance_m, steps=before.steps)
    return replace(step, as_previous=True)


def _gapped(v: _Verb, distances: list[tuple[int, int]]) -> list[_Verb]:
    """A movement verb whose words go on, after "and", "then" or a comma, with a direction or
    distance of their own and no verb ("walks 3 m to the right and then 3 m to the left",
    "walks backward, then forward"): one move per part, each read with the verb. `distances`:
    the character spans of the sentence's distances and step counts."""
    if _move_lemma(v) is None or {t.lower_ for t in v.own} & DIAGONAL_WORDS:
        return [v]  # "diagonally forward and to the left": one direction

    def argument(part: list[Token]) -> bool:
        lo, hi = part[0].idx, part[-1].idx + len(part[-1])
        return any(t.lower_ in DIRECTION_WORDS and not (t.dep_ == "amod" and t.head.lower_ in BODY_PARTS)
                   for t in part) or any(lo <= a < hi for a, _ in distances)

    parts: list[list[Token]] = [[]]
    for t in v.own:
        if t.i > v.token.i and (t.lower_ in ("and", "then", ",") or t.dep_ == "cc"):
            if parts[-1] and parts[-1][-1].lower_ not in ("and", "then", ","):
                parts.append([])
        parts[-1].append(t)
    out: list[list[Token]] = []
    for part in parts:
        words = [t for t in part if t.lower_ not in ("and", "then", ",")]
        if out and words and argument(words) and argument(out[-1]) and v.token not in part:
            out.append(part)
        elif out:
            out[-1] += part
        else:
            out.append(part)
    if len(out) == 1:
        return [v]
    first = _Verb(v.token, v.lemma, out[0])
    rest = [_Verb(v.token, v.lemma, [v.token, *[t for t in p if t.lower_ not in ("and", "then", ",")]],
                  at=next(t.idx for t in p if t.lower_ not in ("and", "then", ",")))
            for p in out[1:]]
    return [first, *rest]


def _lemma(t: Token) -> str:
    lemma = t.lemma_.lower()
    word = t.lower_
    for table in (lx.MOVE_FORMS, lx.ACTION_FORMS, lx.WAIT_FORMS):
        if word in table:
            return table[word]
    return lemma


def _is_verb(t: Token) -> bool:
    if t.dep_ in ("amod", "compound", "det"):
        return False  # a word modifying a noun: "the punching bag", "a walking stick"
    if t.dep_ in ("aux", "auxpass", "pobj") and t.pos_ != "VERB":
        return False
    if t.pos_ == "VERB":
        if t.dep_ == "amod" or (t.dep_ == "pcomp" and t.lemma_ in ("start", "begin")):
            return False  # "where it started"
        return t.lower_ not in ("left",) or t.dep_ in ("ROOT", "conj")
    # the small model's nouns that are verbs here ("he jogs", "squats"): a known verb form at
    # the root of its clause
    if t.dep_ not in ("ROOT", "conj") or t.pos_ not in ("NOUN", "PROPN", "ADJ"):
        return False
    if t.lower_ in lx.MOVE_FORMS or t.lower_ in lx.ACTION_FORMS or t.lower_ in lx.WAIT_FORMS:
        return True
    # "... and turns left", "... and stands": an inflected form of a turning or standing verb
    return t.lemma_.lower() in TURN_LEMMAS | STAND_LEMMAS and t.lower_ != t.lemma_.lower() and \
        t.lower_.endswith(("s", "ing", "ed"))


def _the_character(v: _Verb, protagonist: str | None = None) -> bool:
    """Whether the verb's subject is the character: a person word, a pronoun, a name, the noun
    the story introduced its character with (`protagonist`: "The fighter walks ... the fighter
    kicks"), or none stated (shared with the verb it is conjoined to)."""
    t = v.token
    for _ in range(4):
        # a "subject" after its verb is the small model's misparse of an object ("does some swordplay")
        subj = next((c for c in t.children if c.dep_ in ("nsubj", "nsubjpass") and c.i < t.i), None)
        if subj is not None:
            return subj.pos_ in ("PRON", "PROPN") or subj.lemma_.lower() in PERSON_NOUNS or (
                protagonist is not None and subj.lower_ == protagonist)
        if t.dep_ not in ("conj", "advcl", "xcomp") or t.head.i == t.i:
            return True
        t = t.head
    return True


LAYER_BASES = ("relative", "wander", "locomotion", "circle")


def layer_steps(a: list[Step], b: list[Step]) -> list[Step] | None:
    """Two verbs' steps performed at the same time ("A while B", either order) as one: the
    locomotion's steps carrying the gesture as their upper-body layer (Step.layer). None when
    they are not one locomotion and one gesture (e.g. two gestures: played one after the other)."""
    def moving(g: list[Step]) -> bool:
        return any(s.kind in LAYER_BASES for s in g) and all(s.kind in (*LAYER_BASES, "stand", "turn") for s in g)

    def gesture_of(g: list[Step]) -> bool:
        return all(s.kind == "action" for s in g)

    def standing(g: list[Step]) -> bool:
        return all(s.kind == "stand" for s in g)

    if (standing(a) and gesture_of(b)) or (standing(b) and gesture_of(a)):
        # "stands in place while raising the left hand": the gesture, performed standing, as long
        # as the standing when that is stated
        stand, act = (a, b) if standing(a) else (b, a)
        held = stand[0].duration_s
        return [replace(s, duration_s=held / len(act)) if held is not None and s.duration_s is None else s
                for s in act]
    if moving(a) and gesture_of(b):
        move, act = a, b
    elif moving(b) and gesture_of(a):
        move, act = b, a
    else:
        return None
    return [replace(s, layer=act[0]) if s.kind in LAYER_BASES else s for s in move]


def _is_while(v: _Verb) -> bool:
    """"while waving", "as he walks", or "... and waves at the same time / simultaneously"."""
    if v.token.dep_ == "advcl" and any(c.dep_ == "mark" and c.lower_ in ("while", "as", "whilst")
                                       for c in v.token.children):
        return True
    if v.token.dep_ == "advcl" and v.token.tag_ == "VBG" and not any(c.dep_ == "mark" for c in v.token.children):
        return True  # "walks forward waving his hand", "walking forward, he waves": a participle, at the same time
    # "... and waves at the same time": the phrase may hang on either verb of the pair
    scope = v.token.head.subtree if v.token.dep_ == "conj" else v.own
    words = [t.lower_ for t in scope]
    return "simultaneously" in words or any(words[i:i + 3] == ["the", "same", "time"] for i in range(len(words)))


def _object(v: _Verb) -> Token | None:
    """The verb's object noun; of several (a hyphenated "u-turn" parsed as 'u', '-', 'turn'), the
    last, the head of the noun phrase."""
    objs = [c for c in v.token.children if c.dep_ in ("dobj", "attr", "npadvmod") and c.pos_ in ("NOUN", "PROPN")]
    return objs[-1] if objs else None


def _object_lemma(v: _Verb) -> str | None:
    o = _object(v)
    return None if o is None else o.lemma_.lower()


def _move_lemma(v: _Verb) -> str | None:
    """The movement lemma of a verb: its own, or a light verb's object ("takes three steps")."""
    if v.lemma in lx.MOVE_VERBS and v.lemma not in ("make", "get", "climb", "cross"):
        return v.lemma
    if v.lemma in ("jog",):
        return v.lemma
    if v.lemma in LIGHT_VERBS and _object_lemma(v) in ("step", "pace", "stride", "walk", "jog", "run", "sidestep"):
        lemma = _object_lemma(v)
        return "step" if lemma in ("pace", "stride") else lemma
    if v.lemma == "circle":
        return "walk"
    return None


def _side(v: _Verb) -> str | None:
    """'left' / 'right' when the verb's own words say a side as a direction (not "the left hand")."""
    for t in v.own:
        w = t.lower_
        if w in ("left", "leftward", "leftwards", "right", "rightward", "rightwards"):
            if t.head.pos_ == "NOUN" and t.dep_ == "amod" and t.head.lower_ not in ("side", "direction"):
                continue  # "the left hand"
            if any(a.lower_ == "with" for a in t.ancestors if a.i in {o.i for o in v.own}):
                continue  # "with the right (leg)"
            return "left" if w.startswith("left") else "right"
    return None


def _direction(v: _Verb, wset: set[str]) -> float | None:
    """Travel direction from the facing, degrees (+ = left), or None when the words say none."""
    side = _side(v)
    fwd, back = bool(wset & FORWARD_WORDS), bool(wset & BACKWARD_WORDS) or (
        "back" in wset and v.lemma in ("step", "move", "back", "take", "shuffle", "jump", "hop"))
    if wset & DIAGONAL_WORDS:
        lat = -45.0 if side == "right" else 45.0
        return 180.0 - lat if back else lat
    if side is not None or wset & SIDE_WORDS or v.lemma == "sidestep":
        return -90.0 if side == "right" else 90.0
    if back:
        return 180.0
    if fwd:
        return 0.0
    return None


def _in_place(v: _Verb) -> bool:
    words = [t.lower_ for t in v.own]
    for phrase in IN_PLACE:
        n = len(phrase)
        if any(tuple(words[i:i + n]) == phrase for i in range(len(words) - n + 1)):
            return True
    return False


def _both_sides(v: _Verb) -> bool:
    """"with the left leg and then with the right": both sides named under 'with'."""
    sides = {t.lower_ for t in v.own if t.lower_ in ("left", "right")
             and any(a.lower_ == "with" for a in t.ancestors)}
    return sides == {"left", "right"}


def _phrase(v: _Verb) -> str:
    """An open action's phrase: the verb's lemma and its objects and particles ("clap both hands
    together", "squat deeply"), at most six words, numbers and counts left out."""
    words = [v.lemma]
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
        words.append(t.lower_)
        if len(words) >= 6:
            break
    return " ".join(words)


def _style(text: str, parsed: ParsedText, base: int) -> str | None:
    """The sentence's style (lexicon.STYLE_PATTERNS) read from the story's own words (the
    parse text reads its subjects as "he": "an old man" says 'old')."""
    lo = parsed.to_story[base]
    hi = parsed.to_story[min(base + len(text), len(parsed.to_story) - 1)]
    story_text = parsed.story[lo:hi].lower()
    best: tuple[int, str] | None = None
    for pat, style in lx.STYLE_PATTERNS:
        m = pat.search(story_text)
        if m and (best is None or m.start() < best[0]):
            best = (m.start(), style)
    if best is not None and best[1] == "active" and re.search(r"\bbrisk(ly)?\b", story_text):
        return None  # "briskly" is a speed here, not the energetic style
    return best[1] if best else None


STANDING_WORDS = frozenset({"stand", "stands", "standing", "idle", "still", "wait", "waits", "waiting"})


def standing_captions(steps: list[Step], vocabulary: list[str] | None) -> tuple[list[Step], list[str]]:
    """Standing steps get the database's standing caption as their text where it has one
    ("stand still", "idle"); where it has none they stay 'stand' and retrieval holds the
    database's stillest standing frame (services/retrieval/domain/standing.py): a real
    standing pose, no substitute to warn about. Returns (steps, warnings: none today)."""
    stands = [s for s in steps if s.kind == "stand"]
    if not stands or vocabulary is None:
        return steps, []
    caption = next((c for c in vocabulary if set(c.lower().split()) & STANDING_WORDS), None)
    if caption is not None:
        return [replace(s, text=caption) if s.kind == "stand" else s for s in steps], []
    return steps, []
