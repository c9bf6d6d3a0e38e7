"""The grammar of motion relative to the character, read from a parsed sentence (spaCy Doc).

"a person walks 2 m forward", "takes three steps backward and then turns left", "jogs at
2 m/s", "turns around in place", "walks in a circle clockwise", "stands still for 5 s",
"claps twice while standing", "kicks with the left leg and then with the right", "does it
again": each verb of the sentence with the words that hang from it in the dependency tree
(verb_phrases.py) becomes Steps:

    locomotion verb ("takes N steps")  -> 'relative' (direction from forward, backward, left,
        right, sideways, diagonally; distance in metres or steps; speed in m/s or words),
        'circle', 'wander' ("walks around"), or back to the start
    turning verb                       -> 'turn' (left, right, around, by N deg); a plain walk
        then a quarter turn to a side ("walks and turns left") -> one 'wander' that bends
    stance verb                        -> 'stand' (no travel)
    gesture verb                       -> 'action' (gestures.gesture)
    again / repeat                     -> the previous verb's steps once more
    any other verb                     -> an open action (open_vocabulary.py): a caption at or
        above the similarity floor, or a warning naming the nearest ones

Which lemmas are which, and the direction, speed and simultaneity words, are the declared
grammar of motion (motion_grammar.py). Counts ("twice", "4 times", "several times") repeat a
verb's steps, each a step of its own; two verbs at the same time become one layered step
(layering.py). The sentence comes parsed (parsed_text.py): nothing here parses or matches raw
text.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from services.scheduler.domain import lexicon as lx
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain import verb_phrases as vp
from services.scheduler.domain.errors import InvalidDuration, InvalidRequest
from services.scheduler.domain.gestures import gesture
from services.scheduler.domain.layering import layer_steps
from services.scheduler.domain.lexicon import style_of
from services.scheduler.domain.open_vocabulary import OPEN
from services.scheduler.domain.parsed_text import ParsedText
from services.scheduler.domain.quantities import Quantity, number_value, quantities
from services.scheduler.domain.steps import Step
from services.scheduler.domain.verb_phrases import VerbPhrase

if TYPE_CHECKING:
    from spacy.tokens import Span, Token


@dataclass(frozen=True)
class MotionLimits:
    """What a clause may ask for (a 422 naming the words beyond them)."""

    max_step_s: float  # one step's duration, seconds
    max_distance_m: float = 1000.0  # one relative move, metres
    max_steps: float = 1000.0  # one relative move, steps
    max_speed_mps: float = 12.0  # a stated speed, m/s
    max_repeats: int = 50  # "N times"
    max_turn_deg: float = 3600.0  # a stated turn, degrees


class MotionGrammar:
    """Steps of the parsed sentences (every sentence that names no scene place)."""

    def __init__(self, limits: MotionLimits, open_forms: Mapping[str, str] | None = None,
                 protagonist: str | None = None) -> None:
        self.limits = limits
        self.open_forms = open_forms
        self.protagonist = protagonist  # the story's character as its first sentence names it ("fighter")

    # ------------------------------------------------------------------ which sentences
    def about_someone_else(self, sent: Span) -> bool:
        """Whether every verb of the sentence has a subject that is not the character ("The
        crowd cheers.", "The friend waves back."): nothing of the character's to plan."""
        verbs = [t for t in sent if vp.is_verb(t)]
        return bool(verbs) and not any(vp.the_character(VerbPhrase.of(t), self.protagonist) for t in verbs)

    # ------------------------------------------------------------------ one sentence
    def sentence_steps(self, sent: Span, parsed: ParsedText, max_s: float,
                       placed: Callable[[str, VerbPhrase, ParsedText], list[Step] | None] | None = None,
                       by_verb: bool = False) -> tuple[list[Step], list[str]]:
        """The Steps of one sentence, in the order performed, and its warnings. `placed` reads
        the words of a verb (and the verb, in the parse) that name a scene place: its Steps, or
        None when the words name none. `by_verb`, for a sentence that goes
        from place to place ("walks happily to the kiosk and bows"), reads it verb by verb as
        such sentences are meant: every verb is the character's (a cast's reader gives each
        character its own sentences: "the first friend runs to the gate"), each verb's style is
        in its own words (the bow is not happy),
        a vague move that names no place and says no way, side or time is no step ("comes into
        the park ... and walks to the fountain"), and without captions a verb the built-in
        grammar does not know is no step, or an idle one ("sits for ten seconds") the time
        walked, as the paper does."""
        warnings: list[str] = []
        qs = quantities(sent.text)
        base = sent.start_char
        in_quantity = {t.i for t in sent for q in qs if q.start + base <= t.idx < q.end + base}
        chars = [(q.start + base, q.end + base) for q in qs if q.kind in ("distance", "steps")]
        verbs = [u for v in vp.verb_phrases(sent, in_quantity) for u in vp.gapped(v, chars)]
        style = _style(sent.text, parsed, base)
        groups: list[list[Step]] = []
        pending_while: VerbPhrase | None = None  # "while running, he waves": the while-clause came first
        said = parsed.to_story[base]  # by_verb: where the words of the verb before this one ended
        later: dict[int, list[list[Step]]] = {}  # verb index -> the steps of a "before" clause said ahead of it
        prev: VerbPhrase | None = None  # the verb of the steps last added
        for v in verbs:
            # a quantity's words count where the quantity belongs (own_q), not where the parse hangs them
            ends = [t for t in v.own if t.dep_ not in ("punct", "cc") and t.lower_ != "then" and t.i not in in_quantity
                    and not t.is_space or t.i == v.token.i]
            ends = _around(v, ends, verbs)
            # a quantity belongs to the verb before it ("takes two steps left and waves twice"):
            # the small model often hangs "twice" on the wrong verb
            own_q = [q for q in qs if vp.verb_before(verbs, q.start + base) is v]
            first = min([t.idx for t in ends] + [q.start + base for q in own_q])
            last = max([t.idx + len(t) for t in ends] + [q.end + base for q in own_q])
            span = parsed.span(first, last)
            source = parsed.story[span[0]:span[1]]
            if vp.negated(v):  # "does not wave", "without stopping": nothing to play
                warnings.append(f"'{source}' left out: the story says it does not happen.")
                continue
            mine = by_verb or vp.the_character(v, self.protagonist)
            got = placed(source, v, parsed) if placed is not None and mine else None
            own_style = style
            if by_verb:
                own_style = style_of(parsed.story[said:span[1]].lower())
            if got:  # "walks to the window (while waving)": the place grounded by the rules
                if by_verb:  # "Feeling tired, he walks to the library": the words before it too
                    got = [st if st.style else replace(st, style=own_style) for st in got]
                # a step with a span of its own has it within the verb's words
                here = [replace(st, span=span if st.span is None else (span[0] + st.span[0], span[0] + st.span[1]))
                        for st in got]
                turned_before = bool(groups) and bool(groups[-1]) and all(st.kind == "turn" for st in groups[-1])
                if turned_before and got[0].kind == "locomotion":
                    # "turns around and walks back to the gate": the path turns the character, and
                    # the walk came from the turn's words too
                    turned = groups.pop()[0].span
                    if turned is not None:
                        here[0] = replace(here[0], span=(min(turned[0], span[0]), span[1]))
                steps: list[Step] | None = here
            elif not mine:
                steps = None  # "the birds are singing": not the character's motion
            elif by_verb and vp.move_lemma(v) in mg.VAGUE_MOVES and not _says_how(v, own_q):
                steps = None
            else:
                steps = self._verb_steps(v, parsed, own_q, own_style, source, span, groups, warnings, max_s, by_verb)
            if steps is None:
                continue
            said = span[1]
            first_said = _said_before(v.token)
            if first_said is not None and steps:  # "Before bowing, he walks to the bench": after the walk
                later.setdefault(first_said, []).append(steps)
                continue
            if steps and v.at != v.token.idx and groups:  # a gapped part: as long as the part it goes on from
                steps = [_as_long_as(st, groups[-1][-1]) for st in steps]
            bent = None if prev is None or not groups else \
                _turning_walk(groups[-1], prev, steps, v, own_q, parsed.story)
            prev = v
            if bent is not None:  # "walks and turns left": one walk that bends
                groups[-1] = bent
                continue
            after_while = pending_while is not None and pending_while.token.head.i == v.token.i
            if (vp.is_simultaneous(v) or after_while) and steps and groups:
                layered = layer_steps(groups[-1], steps)
                if layered is not None:  # "waves while walking", "walks while waving": one layered move
                    groups[-1] = layered
                    pending_while = None
                    continue
                warnings.append(_one_after_the_other(groups[-1], steps))
            pending_while = v if vp.is_simultaneous(v) and steps else None
            groups.append(steps)
            groups += later.pop(v.token.i, [])
        groups += [g for gs in later.values() for g in gs]
        return [s for g in groups for s in g], warnings

    def _verb_steps(self, v: VerbPhrase, parsed: ParsedText, qs: list[Quantity], style: str | None,
                    source: str, span: tuple[int, int], groups: list[list[Step]], warnings: list[str],
                    max_s: float, by_verb: bool = False) -> list[Step] | None:
        words = [t.lower_ for t in v.own]
        wset = set(words)
        lemma = v.lemma
        known = (lemma in mg.TURN_VERBS | mg.STANCE_VERBS | mg.REPEAT_VERBS or lemma in mg.GESTURE_VERBS
                 or vp.object_lemma(v) in mg.GESTURE_VERBS
                 or vp.move_lemma(v) is not None or (lemma in mg.LIGHT_VERBS and "again" in wset)
                 or (lemma in mg.LIGHT_VERBS and (vp.object_lemma(v) in mg.LIGHT_OBJECTS
                                               or any(q.kind == "angle" for q in qs))))
        if not known and (lemma in mg.DESCRIBING_VERBS or lemma in mg.NARRATIVE_VERBS):
            return None
        if not known and self.open_forms is None and by_verb:
            if lemma in mg.IDLE_VERBS:  # "sits for ten seconds", no captions: the time walked
                return [Step("wander", "walk", style_of(source.lower()), None, self._duration(qs, max_s), fill=True,
                             source=source, span=span)]
            return []
        if not known and self.open_forms is None:
            warnings.append(f"'{source}' left out: '{vp.phrase(v, parsed)}' is no motion the built-in vocabulary "
                            "knows (no database captions to compare it with).")
            return None
        count = self._count(qs)
        duration = self._duration(qs, max_s)
        if vp.is_simultaneous(v) and lemma in mg.STANCE_VERBS:
            return None  # "claps while standing": the action is performed standing
        if lemma in mg.REPEAT_VERBS or (lemma in mg.LIGHT_VERBS and "again" in wset and not vp.object_of(v)):
            if not groups:
                warnings.append(f"'{source}': nothing before it to repeat; left out.")
                return []
            # "does it again": the previous motion once more (its last repetition), `count` times
            return [replace(groups[-1][-1], span=span, source=source) for _ in range(count)]
        noun = vp.object_lemma(v)
        if lemma in mg.LIGHT_VERBS | mg.GESTURE_CARRIERS and noun in mg.GESTURE_VERBS:
            # "throws three punches", "takes a bow", "gives a wave": the noun's gesture
            lemma = noun
            obj = vp.object_of(v)
            num = next((c for c in obj.children if c.dep_ == "nummod"), None) if obj is not None else None
            if num is not None and count == 1:
                n = number_value(num.text)
                if n is not None:
                    count = max(1, int(round(self._check(Quantity("count", n, 0, 0, num.text), n,
                                                          float(self.limits.max_repeats), "repetitions"))))
        if lemma in mg.TURN_VERBS or (lemma in mg.LIGHT_VERBS and (noun in mg.TURN_OBJECTS
                                                            or any(q.kind == "angle" for q in qs))):
            return [self._turn(v, wset, qs, style, source, span, duration) for _ in range(count)]
        if lemma in mg.STANCE_VERBS or (lemma in mg.LIGHT_VERBS and noun in mg.REST_OBJECTS):  # "takes a rest"
            if lemma in mg.STOP_VERBS and duration is None:
                duration = mg.STOP_S
            return [Step("stand", "stand", style, None, duration, source=source, span=span)
                    for _ in range(count)]
        move = vp.move_lemma(v)
        obj = vp.object_of(v)
        if move is not None and obj is not None and obj.lemma_.lower() in mg.BODY_PARTS and \
                not any(c.dep_ == "nummod" for c in obj.children):
            move = None  # "crosses arms": not a journey ("walks 3 feet" is one)
        if move is not None:
            return self._move(v, parsed, move, wset, qs, style, source, span, duration, count, warnings)
        if lemma in mg.GESTURE_VERBS:
            after = [t.lower_ for t in v.own if t.i > v.token.i]
            act = gesture(lemma, after, duration)
            sides = vp.both_sides(v)
            if sides:
                return [Step("action", act, style, None, duration, source=source, span=span)
                        for _ in range(max(count, 2))]
            return [Step("action", act, style, None, duration, source=source, span=span)
                    for _ in range(count)]
        # a motion no rule knows: an open action, matched to the captions or named as missing
        phrase = vp.phrase(v, parsed)
        n = max(count, 2) if vp.both_sides(v) else count
        return [Step("action", OPEN, style, None, duration, source=source, text=phrase, span=span)
                for _ in range(n)]

    # ------------------------------------------------------------------ kinds
    def _turn(self, v: VerbPhrase, wset: set[str], qs: list[Quantity], style: str | None, source: str,
              span: tuple[int, int], duration: float | None) -> Step:
        angle = next((q for q in qs if q.kind == "angle"), None)
        sign = -1.0 if vp.side(v) == "right" or wset & mg.CLOCKWISE_WORDS else 1.0
        if angle is not None:
            deg = self._check(angle, angle.value, self.limits.max_turn_deg, "turn")
        elif wset & mg.AROUND_WORDS or "u" in wset or vp.object_lemma(v) == "u-turn":
            deg = 180.0
        elif v.lemma == "spin" or wset & mg.FULL_TURN_WORDS:
            deg = 360.0
        else:
            deg = 90.0  # a side, or none said
        in_place = vp.in_place(v) or v.lemma in mg.SPIN_VERBS
        return Step("turn", "turn", style, None, duration, source=source, span=span,
                    turn_deg=sign * deg, in_place=in_place)

    def _move(self, v: VerbPhrase, parsed: ParsedText, lemma: str, wset: set[str], qs: list[Quantity],
              style: str | None, source: str, span: tuple[int, int], duration: float | None, count: int,
              warnings: list[str]) -> list[Step]:
        action, factor = mg.LOCOMOTION_VERBS.get(lemma, ("walk", 1.0))
        factor *= vp.speed_factor(v)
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
        if vp.in_place(v):  # "jogs in place": no clip travels nowhere; a motion of its own
            return [Step("action", OPEN, style, None, duration, source=source, span=span,
                         text=vp.phrase(v, parsed)) for _ in range(count)]
        back_words = {"back"} & wset
        if back_words and lemma in mg.RETURN_VERBS and \
                not (wset & mg.BACKWARD_WORDS) and steps is None and distance is None:
            return [Step("locomotion", action, style, None, duration, factor, to_start=True, source=source,
                         span=span) for _ in range(count)]
        if lemma == "return":
            return [Step("locomotion", action, style, None, duration, factor, to_start=True, source=source,
                         span=span) for _ in range(count)]
        if wset & mg.CIRCLE_WORDS or lemma in mg.CIRCLE_WORDS or wset & (mg.CLOCKWISE_WORDS | mg.COUNTER_WORDS):
            counter = vp.counter_clockwise(v.own)
            turn = 360.0 if counter or not wset & mg.CLOCKWISE_WORDS else -360.0
            return [Step("circle", action, style, None, duration, factor, source=source, span=span,
                         turn_deg=turn, speed_mps=speed) for _ in range(count)]
        direction = vp.direction(v, wset)
        if direction is None and back_words:
            direction = 180.0  # "walks 5 m back": a stated way back
        if direction is None:
            if wset & mg.WANDER_WORDS:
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


# ---------------------------------------------------------------------- steps
def _one_after_the_other(before: list[Step], now: list[Step]) -> str:
    """The warning for two motions asked at the same time that cannot be layered (a turn and a
    gesture, two gestures): they are played one after the other."""
    return (f"'{before[0].source}' and '{now[0].source}' at the same time: only a gesture over a walk, run or "
            "standing can be layered; played one after the other.")


def _said_before(t: Token) -> int | None:
    """The index of the verb that a "before" clause said ahead of it happens before ("Before
    bowing, he walks", "Before he walks to the bench, he bows"): that verb is performed first."""
    if t.dep_ == "advcl" and any(c.dep_ == "mark" and c.lower_ == "before" for c in t.children):
        head = t.head
    elif t.dep_ == "pcomp" and t.head.lower_ == "before":
        head = t.head.head
    else:
        return None
    return head.i if head.i > t.i else None


def _around(v: VerbPhrase, ends: list[Token], verbs: list[VerbPhrase]) -> list[Token]:
    """The verb's words next to it, up to the words of another verb: "After dancing for 6
    seconds, he jogs to the cafe" ('After' hangs on 'jogs'): the jog's words are "he jogs to
    the cafe", not the dance's too."""
    others = [t.i for u in verbs if u.token.i != v.token.i for t in u.own]
    lo = max((i for i in others if i < v.token.i), default=-1)
    hi = min((i for i in others if i > v.token.i), default=len(v.token.doc))
    return [t for t in ends if lo < t.i < hi] or ends


def _turning_walk(walked: list[Step], walk: VerbPhrase, turned: list[Step] | None, turn: VerbPhrase,
                  turn_qs: list[Quantity], story: str) -> list[Step] | None:
    """"walks and turns left (for 2 s)": a walk saying no direction, distance or speed, then a
    quarter turn to a side said with no angle, is one walk that bends (the walk-turn clip,
    Timeline.wander); None for any other two motions."""
    if len(walked) != 1 or not turned or len(turned) != 1:
        return None
    (w,), (t,) = walked, turned
    plain_walk = (w.kind == "relative" and w.action == "walk" and w.distance_m is None and w.steps is None
                  and w.speed_mps is None and not w.as_previous and w.layer is None
                  and vp.direction(walk, {x.lower_ for x in walk.own}) is None)
    side = vp.side(turn)
    plain_turn = (t.kind == "turn" and abs(t.turn_deg) == 90.0 and not t.in_place and side is not None
                  and not any(q.kind == "angle" for q in turn_qs) and not vp.is_simultaneous(turn))
    if not (plain_walk and plain_turn) or (w.duration_s is not None and t.duration_s is not None):
        return None
    if w.span is None or t.span is None:
        return None
    span = (w.span[0], t.span[1])
    return [replace(w, kind="wander", action=f"walk-turn-{side}", duration_s=t.duration_s or w.duration_s,
                    span=span, source=story[span[0]:span[1]])]


# words that make a vague move a motion of its own ("goes back", "moves to the left", "steps back")
_HOW_WORDS = frozenset({"back", "backwards", "backward", "left", "right", "sideways", "leftwards", "rightwards",
                        "leftward", "rightward", "there", "home", "start", "beginning", "origin"})


def _says_how(v: VerbPhrase, qs: list[Quantity]) -> bool:
    """Whether a vague move's words say a way, side or time ("goes back", "steps to the left",
    "takes two steps back", "moves for 5 s"), not only where it comes from ("comes into the park")."""
    return not _HOW_WORDS.isdisjoint(t.lower_ for t in v.own) or any(q.kind in ("time", "distance", "steps")
                                                                    for q in qs)


def _as_long_as(step: Step, before: Step) -> Step:
    """A relative move with no length of its own ("walks 3 m to the right and then to the left",
    "walks backward, then forward") goes as far as the move before it."""
    if step.kind != "relative" or before.kind != "relative" or step.distance_m is not None \
            or step.steps is not None or step.duration_s is not None:
        return step
    if before.distance_m is not None or before.steps is not None:
        return replace(step, distance_m=before.distance_m, steps=before.steps)
    return replace(step, as_previous=True)


def _style(text: str, parsed: ParsedText, base: int) -> str | None:
    """The sentence's style (lexicon.STYLE_PATTERNS) read from the story's own words (the
    parse text reads its subjects as "he": "an old man" says 'old')."""
    lo = parsed.to_story[base]
    hi = parsed.to_story[min(base + len(text), len(parsed.to_story) - 1)]
    story_text = parsed.story[lo:hi].lower()
    best: tuple[int, str, str] | None = None
    for pat, style in lx.STYLE_PATTERNS:
        m = pat.search(story_text)
        if m and (best is None or m.start() < best[0]):
            best = (m.start(), style, m.group(0))
    if best is None or best[2] in mg.SPEED_WORDS:
        return None  # "briskly" is a speed here (vp.speed_factor), not the energetic style
    return best[1]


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
