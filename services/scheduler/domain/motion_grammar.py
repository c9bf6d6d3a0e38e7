"""The grammar of motion: every word the language layer reads as motion, declared once.

The parse (spaCy: lemmas, parts of speech, dependencies) says which word is a verb and what
hangs from it; this module says what those words mean for a body: which lemmas are verbs of
locomotion, of gesture, of stance and of turning, which words are directions, speeds and
simultaneity, and the units of the quantities a motion is measured in. The readers
(verb_phrases.py, motion_language.py, quantities.py, story_reader.py) hold
no word lists of their own for these.
"""

from __future__ import annotations

# ---------------------------------------------------------------------- verbs
# Locomotion: lemma -> (gait content, speed factor on the gait's steady speed).
LOCOMOTION_VERBS: dict[str, tuple[str, float]] = {
    "walk": ("walk", 1.0), "stroll": ("walk", 0.8), "wander": ("walk", 0.85), "go": ("walk", 1.0),
    "head": ("walk", 1.0), "move": ("walk", 1.0), "return": ("walk", 1.0), "come": ("walk", 1.0),
    "approach": ("walk", 1.0), "proceed": ("walk", 1.0), "travel": ("walk", 1.0),
    "march": ("walk", 1.1), "storm": ("walk", 1.2), "amble": ("walk", 0.8), "saunter": ("walk", 0.85),
    "trudge": ("walk", 0.75), "limp": ("walk", 0.6), "stride": ("walk", 1.15),
    "tiptoe": ("walk", 0.6), "sneak": ("walk", 0.8), "continue": ("walk", 1.0),
    "step": ("walk", 1.0), "pace": ("walk", 1.0), "cross": ("walk", 1.0), "reach": ("walk", 1.0),
    "visit": ("walk", 1.0), "get": ("walk", 1.0), "make": ("walk", 1.0), "back": ("walk-back", 1.0),
    "sidestep": ("walk-left", 1.0), "shuffle": ("walk", 0.7), "climb": ("walk", 0.8),
    "jog": ("run", 0.75), "run": ("run", 1.0), "hurry": ("run", 0.9), "rush": ("run", 1.0),
    "trot": ("run", 0.8), "scurry": ("run", 0.9), "charge": ("run", 1.1), "flee": ("run", 1.1),
    "race": ("dash", 1.0), "sprint": ("dash", 1.0), "dash": ("dash", 1.0), "bolt": ("dash", 1.0),
}
# locomotion lemmas that are no journey of their own in a relative sentence ("makes a turn",
# "gets up", "climbs": a motion to match or name, "crosses arms")
NOT_RELATIVE_MOVES = frozenset({"make", "get", "climb", "cross"})
# the object of a light verb that is a move ("takes three steps", "goes for a jog")
MOVE_OBJECTS: dict[str, str] = {"step": "step", "pace": "step", "stride": "step", "walk": "walk", "jog": "jog",
                                "run": "run", "sidestep": "sidestep"}

# Gesture: lemma -> handler (gestures.gesture reads the words after it for the content).
GESTURE_VERBS: dict[str, str] = {
    "wave": "wave", "bow": "bow", "curtsy": "bow", "kick": "kick", "punch": "punch",
    "hit": "punch", "strike": "punch", "jab": "punch", "box": "punch", "fight": "punch",
    "slash": "slash", "slice": "slash", "swing": "slash", "dance": "dance", "raise": "raise",
    "lift": "raise", "cheer": "raise-both", "celebrate": "raise-both", "salute": "raise-right",
    "guide": "guide", "point": "guide", "gesture": "guide", "show": "show", "call": "call",
    "shout": "call", "yell": "call", "beckon": "call", "holler": "call", "respond": "respond",
    "reply": "respond", "answer": "respond", "nod": "respond", "acknowledge": "respond",
    "say": "say", "bid": "say", "goodbye": "bye-noun", "farewell": "bye-noun",
}
# verbs whose object noun is a gesture ("throws three punches", "takes a bow", "gives a wave")
GESTURE_CARRIERS = frozenset({"throw", "deliver", "land"})

# Idle verbs of the place readers: the time spent at a place (sit, relax: matched or named).
IDLE_VERBS = frozenset({"wait", "rest", "pause", "stand", "linger", "stay", "sit", "relax", "idle", "loiter"})
# idle verbs that mean standing still (IDLE_VERBS also has "sit", "relax": not standing)
STANDING_WAITS = frozenset({"wait", "rest", "pause", "stand", "linger", "stay", "idle", "loiter"})
# movement verbs that say nothing on their own ("goes to dance", "comes in through the path")
VAGUE_MOVES = frozenset({"go", "come", "get", "make", "move", "head", "proceed", "continue", "travel",
                         "cross", "reach", "visit", "approach", "return", "step", "climb"})
# Stance: no travel, a standing pose held ("stands still", "waits", "stops").
STANCE_VERBS = frozenset({"stand", "wait", "pause", "rest", "stay", "remain", "idle", "freeze",
                          "stop", "halt", "linger", "loiter", "hold"})
STOP_VERBS = frozenset({"stop", "halt"})  # "... and stops": a halt of STOP_S
STOP_S = 1.0  # seconds
# Turning on the spot; spinning ones turn in place.
TURN_VERBS = frozenset({"turn", "rotate", "spin", "pivot", "twirl", "swivel"})
SPIN_VERBS = frozenset({"spin", "pivot", "twirl", "swivel"})
TURN_OBJECTS = frozenset({"turn", "u-turn", "spin"})  # "makes a u-turn"
REPEAT_VERBS = frozenset({"repeat", "redo"})

# Light verbs: their object names the motion ("takes three steps", "makes a u-turn", "does
# it again"); another object ("does a handstand") is a motion to match to the captions or name.
LIGHT_VERBS = frozenset({"take", "make", "do", "perform", "execute", "give", "have"})
LIGHT_OBJECTS = frozenset({"step", "pace", "stride", "walk", "jog", "run", "sidestep", "turn", "u-turn", "spin",
                           "circle", "lap", "break", "rest", "pause", "it", "that", "this", "same", "motion",
                           "movement", "thing"})
REST_OBJECTS = frozenset({"rest", "pause", "break"})  # "takes a break": standing
# verbs that take another verb: "starts walking", "keeps running", "tries to jump"
CATENATIVE_VERBS = frozenset({"start", "begin", "keep", "continue", "try", "go", "proceed", "decide",
                              "want", "attempt", "finish", "stop", "resume", "like", "love", "need"})
# verbs that describe ("is happy", "looks tired") or narrate ("decides to spend a few hours",
# "brings water"): no motion, not open actions
DESCRIBING_VERBS = frozenset({"be", "have", "seem", "look", "feel", "appear", "become", "get", "see",
                              "hear", "think", "know", "want", "need", "like", "love", "hope", "notice",
                              "let", "say", "tell", "start", "begin", "keep", "try", "use", "finish",
                              "decide", "attempt", "resume", "can", "will", "would", "could", "should",
                              "may", "might", "must", "mean", "live", "belong", "enjoy", "find", "face",
                              "realise", "realize", "remember"})
NARRATIVE_VERBS = frozenset({"spend", "bring", "carry", "decide", "plan", "read", "watch",
                             "listen", "wonder", "smell", "greet", "meet", "arrive", "leave", "pass",
                             "glide", "grow", "shine", "sparkle", "blow", "cover", "wear", "hold", "contain"})

# ---------------------------------------------------------------------- nouns
PERSON_NOUNS = frozenset({"person", "man", "woman", "boy", "girl", "human", "character", "figure", "guy",
                          "lady", "gentleman", "child", "kid", "individual", "actor", "subject", "dancer",
                          "player", "adult", "someone", "somebody", "he", "she", "they", "i", "we", "you"})
# adjectives of a subject noun phrase ("an old man walks"): read with it (parsed_text.py)
PERSON_ADJECTIVES = frozenset({"young", "old", "elderly", "tall", "short", "little", "small", "big", "happy", "sad",
                               "tired", "angry", "proud", "shy", "nervous", "strong", "older", "younger",
                               "middle-aged"})
BODY_PARTS = frozenset({"arm", "arms", "hand", "hands", "leg", "legs", "foot", "feet", "head", "knee",
                        "knees", "finger", "fingers", "shoulder", "shoulders", "hip", "hips", "body", "torso"})

# ---------------------------------------------------------------------- directions
FORWARD_WORDS = frozenset({"forward", "forwards", "ahead", "onward", "onwards", "straight"})
BACKWARD_WORDS = frozenset({"backward", "backwards", "reverse", "backwardly"})
SIDE_WORDS = frozenset({"sideways", "sidewards", "sideway", "laterally"})
DIAGONAL_WORDS = frozenset({"diagonally", "diagonal"})
LEFT_WORDS = frozenset({"left", "leftward", "leftwards"})
RIGHT_WORDS = frozenset({"right", "rightward", "rightwards"})
DIRECTION_WORDS = FORWARD_WORDS | BACKWARD_WORDS | SIDE_WORDS | LEFT_WORDS | RIGHT_WORDS | frozenset({"back", "around"})
SIDE_NOUNS = frozenset({"side", "direction"})  # "to the left side": still a direction
AROUND_WORDS = frozenset({"around", "round", "back"})  # "turns around": 180 degrees
FULL_TURN_WORDS = frozenset({"full", "circle", "360"})
WANDER_WORDS = frozenset({"around", "about"})  # "walks around": wandering
# where a verb with "back" is a step backwards ("steps back") rather than a way back ("walks back")
BACK_STEP_VERBS = frozenset({"step", "move", "back", "take", "shuffle", "jump", "hop"})
RETURN_VERBS = frozenset({"walk", "go", "come", "run", "return", "head", "jog", "move"})
CLOCKWISE_WORDS = frozenset({"clockwise"})
COUNTER_WORDS = frozenset({"counterclockwise", "anticlockwise", "counter-clockwise", "anti-clockwise"})
COUNTER_PREFIXES = frozenset({"counter", "anti"})  # "counter clockwise", "anti - clockwise" (tokens)
CIRCLE_WORDS = frozenset({"circle"})
# "in place", "on the spot": a preposition and its object
IN_PLACE: dict[str, frozenset[str]] = {"place": frozenset({"in"}), "spot": frozenset({"on"})}

# ---------------------------------------------------------------------- manner
# speed words of a locomotion -> factor on its gait's steady speed; an intensifier ("very")
# before one of VERY_SPEED gives that factor instead
SPEED_WORDS: dict[str, float] = {
    "briskly": 1.25, "brisk": 1.25, "leisurely": 0.8, "casually": 0.8,
    "slowly": 0.7, "unhurriedly": 0.7, "carefully": 0.7, "cautiously": 0.7, "sluggishly": 0.7,
    "quickly": 1.3, "fast": 1.3, "swiftly": 1.3, "hastily": 1.3, "rapidly": 1.3, "speedily": 1.3,
    "hurry": 1.3,  # "in a hurry"
}
VERY_SPEED: dict[str, float] = {"slowly": 0.55, "quickly": 1.45, "fast": 1.45}
INTENSIFIERS = frozenset({"very", "really", "extremely"})
PACE_NOUNS = frozenset({"pace", "speed"})
NORMAL_PACE = frozenset({"normal", "regular", "steady", "moderate", "usual", "average"})  # factor 1.0

# ---------------------------------------------------------------------- simultaneity
WHILE_MARKS = frozenset({"while", "as", "whilst"})  # "while waving", "as he walks"
SIMULTANEOUS_ADVERBS = frozenset({"simultaneously", "concurrently", "meanwhile"})
# "at the same time": this noun with this modifier
SAME_TIME = ("time", "same")

# ---------------------------------------------------------------------- quantities
QuantityUnit = tuple[str, float]  # (kind, factor to metres / steps / m/s / seconds / degrees / times)
UNITS: dict[str, QuantityUnit] = {
    "m": ("distance", 1.0), "metre": ("distance", 1.0), "metres": ("distance", 1.0),
    "meter": ("distance", 1.0), "meters": ("distance", 1.0), "cm": ("distance", 0.01),
    "centimetre": ("distance", 0.01), "centimetres": ("distance", 0.01),
    "centimeter": ("distance", 0.01), "centimeters": ("distance", 0.01),
    "km": ("distance", 1000.0), "kilometre": ("distance", 1000.0),
    "kilometres": ("distance", 1000.0), "kilometer": ("distance", 1000.0),
    "kilometers": ("distance", 1000.0),
    "ft": ("distance", 0.3048), "foot": ("distance", 0.3048), "feet": ("distance", 0.3048),
    "yard": ("distance", 0.9144), "yards": ("distance", 0.9144),
    "step": ("steps", 1.0), "steps": ("steps", 1.0), "pace": ("steps", 1.0),
    "paces": ("steps", 1.0), "stride": ("steps", 1.0), "strides": ("steps", 1.0),
    "m/s": ("speed", 1.0), "mps": ("speed", 1.0), "metres per second": ("speed", 1.0),
    "meters per second": ("speed", 1.0), "metre per second": ("speed", 1.0),
    "meter per second": ("speed", 1.0), "km/h": ("speed", 1 / 3.6), "kmh": ("speed", 1 / 3.6),
    "kph": ("speed", 1 / 3.6), "kilometres per hour": ("speed", 1 / 3.6),
    "kilometers per hour": ("speed", 1 / 3.6), "mph": ("speed", 0.44704),
    "miles per hour": ("speed", 0.44704),
    "s": ("time", 1.0), "sec": ("time", 1.0), "secs": ("time", 1.0), "second": ("time", 1.0),
    "seconds": ("time", 1.0), "min": ("time", 60.0), "mins": ("time", 60.0),
    "minute": ("time", 60.0), "minutes": ("time", 60.0), "h": ("time", 3600.0),
    "hr": ("time", 3600.0), "hrs": ("time", 3600.0), "hour": ("time", 3600.0),
    "hours": ("time", 3600.0), "day": ("time", 86400.0), "days": ("time", 86400.0),
    "degrees": ("angle", 1.0), "degree": ("angle", 1.0), "deg": ("angle", 1.0), "°": ("angle", 1.0),
    "times": ("count", 1.0), "time": ("count", 1.0), "reps": ("count", 1.0),
    "repetitions": ("count", 1.0),
}
# counts said in one word ("twice"), and vague amounts ("a few steps", "several times")
COUNT_WORDS: dict[str, float] = {"once": 1.0, "twice": 2.0, "thrice": 3.0}
VAGUE_AMOUNTS: dict[str, float] = {"a few": 3.0, "a couple of": 2.0, "a couple": 2.0, "few": 3.0,
                                   "several": 3.0, "a number of": 3.0, "some": 3.0, "many": 5.0}
# a turn said as a part of a full one: "a quarter turn", "half a turn", "a full turn"
TURN_PARTS: dict[str, float] = {"quarter": 90.0, "half": 180.0, "three-quarter": 270.0, "three quarter": 270.0,
                                "full": 360.0, "whole": 360.0, "complete": 360.0}
NUMBER_WORDS: dict[str, float] = {
    w: float(i)
    for i, w in enumerate(
        "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
        "fifteen sixteen seventeen eighteen nineteen".split()
    )
}
NUMBER_WORDS.update({w: float(10 * (i + 2)) for i, w in enumerate(
    "twenty thirty forty fifty sixty seventy eighty ninety".split())})
NUMBER_WORDS.update({"a": 1.0, "an": 1.0, "couple": 2.0, "few": 3.0, "several": 5.0,
                     "dozen": 12.0, "hundred": 100.0, "thousand": 1000.0})


# ---------------------------------------------------------------------- word forms
def forms(base: str, *extra: str) -> set[str]:
    """Regular English verb forms of `base` (walks, walked, walking, dances, danced, ...)."""
    out = {base, *extra}
    if base.endswith("e"):
        out |= {base + "s", base + "d", base[:-1] + "ing"}
    elif base.endswith("y") and base[-2] not in "aeiou":
        out |= {base[:-1] + "ies", base[:-1] + "ied", base + "ing"}
    elif base.endswith(("s", "sh", "ch", "x")):
        out |= {base + "es", base + "ed", base + "ing"}
    else:
        out |= {base + "s", base + "ed", base + "ing"}
    return out


_IRREGULAR: dict[str, set[str]] = {
    "go": {"went", "gone", "goes", "going"}, "come": {"came", "comes", "coming"},
    "run": {"ran", "running", "runs"}, "stride": {"strode", "striding"},
    "flee": {"fled", "flees", "fleeing"}, "get": {"got", "gets", "getting"},
    "make": {"made", "makes", "making"}, "jog": {"jogging", "jogged"},
    "step": {"stepping", "stepped"}, "sidestep": {"sidestepping", "sidestepped"},
    "hit": {"hitting"}, "strike": {"struck", "striking"}, "swing": {"swung", "swinging"},
    "fight": {"fought"}, "say": {"said", "says"}, "bid": {"bidding", "bids"},
    "show": {"showed", "shown"}, "nod": {"nodded", "nodding"}, "box": {"boxes", "boxed", "boxing"},
    "stand": {"stood"}, "sit": {"sat", "sitting"}, "spin": {"spun", "spinning"},
}


def _form_table(lemmas: object) -> dict[str, str]:
    out: dict[str, str] = {}
    for lemma in lemmas:  # type: ignore[attr-defined]
        for f in forms(lemma, *_IRREGULAR.get(lemma, ())):
            out.setdefault(f, lemma)
    return out


# word form -> lemma, for words read before the parse and for nouns the small model tags
# where a verb is meant ("he jogs", "squats")
LOCOMOTION_FORMS = _form_table(LOCOMOTION_VERBS)
GESTURE_FORMS = _form_table(GESTURE_VERBS)
IDLE_FORMS = _form_table(IDLE_VERBS)
TURN_FORMS = _form_table(TURN_VERBS)
# every form of a locomotion, gesture or idle verb (a word of the story before any parse)
VERB_FORMS = frozenset(LOCOMOTION_FORMS) | frozenset(GESTURE_FORMS) | frozenset(IDLE_FORMS)
# "throws both arms up", "holds her hands up": a raise when "up" follows
RAISE_FORMS = frozenset({"throw", "throws", "threw", "throwing", "put", "puts", "putting", "hold", "holds",
                         "held", "holding", "stick", "sticks", "stuck"})

# the words that part one verb's words ("walks to the well, then to the gazebo"), longest first
PART_CONNECTIVES = (("as", "soon", "as"), ("and", "then"), ("after", "that"), ("later", "on"), ("at", "last"),
                    ("once", "there"), ("when", "done"), (",",), ("then",), ("afterwards",), ("afterward",),
                    ("finally",), ("next",), ("later",), ("and",), ("while",), ("before",), ("eventually",),
                    ("subsequently",), ("lastly",))
# connectives that start a new step in sequence (a comma after one does not replace it)
SEQUENCE_CONNECTIVES = frozenset({"then", "and then", "after that", "afterwards", "afterward", "finally", "next",
                                  "later", "later on", "eventually", "subsequently", "lastly", "at last",
                                  "once there", "when done", "as soon as", "before", "while"})
# a verbless part starting with one of these goes on with the move before ("then to the gate")
CONTINUES_MOVE = ("to", "towards", "toward", "into", "back", "on", "over")
