"""Word lists of the embedded story parser: verbs, manners, styles, durations, numbers."""

from __future__ import annotations

import re
from collections.abc import Sequence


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


# Movement verbs: lemma -> (gait content, speed factor).
MOVE_VERBS: dict[str, tuple[str, float]] = {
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
_IRREGULAR = {
    "go": {"went", "gone", "goes", "going"}, "come": {"came", "comes", "coming"},
    "run": {"ran", "running", "runs"}, "stride": {"strode", "striding"},
    "flee": {"fled", "flees", "fleeing"}, "get": {"got", "gets", "getting"},
    "make": {"made", "makes", "making"}, "jog": {"jogging", "jogged"},
    "step": {"stepping", "stepped"}, "sidestep": {"sidestepping", "sidestepped"},
}

# Gesture verbs: lemma -> handler name (resolved in the parser with the words that follow).
ACTION_VERBS: dict[str, str] = {
    "wave": "wave", "bow": "bow", "curtsy": "bow", "kick": "kick", "punch": "punch",
    "hit": "punch", "strike": "punch", "jab": "punch", "box": "punch", "fight": "punch",
    "slash": "slash", "slice": "slash", "swing": "slash", "dance": "dance", "raise": "raise",
    "lift": "raise", "cheer": "raise-both", "celebrate": "raise-both", "salute": "raise-right",
    "guide": "guide", "point": "guide", "gesture": "guide", "show": "show", "call": "call",
    "shout": "call", "yell": "call", "beckon": "call", "holler": "call", "respond": "respond",
    "reply": "respond", "answer": "respond", "nod": "respond", "acknowledge": "respond",
    "say": "say", "bid": "say", "goodbye": "bye-noun", "farewell": "bye-noun",
}
_IRREGULAR_ACTION = {
    "hit": {"hitting"}, "strike": {"struck", "striking"}, "swing": {"swung", "swinging"},
    "fight": {"fought"}, "say": {"said", "says"}, "bid": {"bidding", "bids"},
    "show": {"showed", "shown"}, "nod": {"nodded", "nodding"}, "box": {"boxes", "boxed", "boxing"},
}

# Idle verbs: the time is filled with walking, as the paper does.
WAIT_VERBS = {"wait", "rest", "pause", "stand", "linger", "stay", "sit", "relax", "idle", "loiter"}
_IRREGULAR_WAIT = {"stand": {"stood"}, "sit": {"sat", "sitting"}}


def _table(lemmas, irregular) -> dict[str, str]:  # noqa: ANN001
    out: dict[str, str] = {}
    for lemma in lemmas:
        for f in forms(lemma, *irregular.get(lemma, ())):
            out.setdefault(f, lemma)
    return out


MOVE_FORMS = _table(MOVE_VERBS, _IRREGULAR)
ACTION_FORMS = _table(ACTION_VERBS, _IRREGULAR_ACTION)
WAIT_FORMS = _table(WAIT_VERBS, _IRREGULAR_WAIT)
# Words that look like verb forms but are not (as nouns/adjectives here).
NOT_VERBS = {"back", "backed", "boxes", "show", "shows", "showed", "shown", "pace", "point",
             "get", "make", "made", "step", "cross"}

FAREWELLS = {"goodbye", "bye", "farewell", "byebye"}  # after "says"/"waves": a goodbye

NEGATIONS = {"not", "never", "n't", "don't", "doesn't", "didn't", "won't", "without", "instead",
             "cannot", "can't", "no"}

# Style phrases (regex over lower-case text) -> canonical style.
STYLE_PATTERNS: list[tuple[re.Pattern[str], str]] = [
    (re.compile(p), s)
    for p, s in [
        (r"\b(happily|cheerfully|joyfully|gleefully|merrily|happy|cheerful|joyful|gleeful|"
         r"delighted|with joy|joyously)\b", "happy"),
        (r"\b(sadly|sorrowfully|gloomily|dejectedly|mournfully|sad|unhappy|gloomy|sorrowful|"
         r"depressed|downcast|heartbroken)\b", "sad"),
        (r"\b(angrily|furiously|irritably|angry|furious|mad|enraged|in a rage|in anger|"
         r"annoyed)\b", "angry"),
        (r"\b(proudly|triumphantly|confidently|arrogantly|proud|triumphant|confident|"
         r"arrogant|with pride)\b", "proud"),
        (r"\b(timidly|shyly|nervously|hesitantly|anxiously|insecurely|timid|shy|nervous|"
         r"hesitant|insecure|unsure|without confidence|not confident|not-confident)\b",
         "not-confident"),
        (r"\b(masculine|masculinely|manly|in a manly way|masculinity)\b", "masculinity"),
        (r"\b(feminine|femininely|gracefully|like a lady|ladylike)\b", "feminine"),
        (r"\b(childishly|childish|playfully|playful|youthfully|youthful|like a (?:child|kid|"
         r"little (?:boy|girl)|toddler))\b", "childish"),
        (r"\b(like an? (?:old|elderly|aged) (?:man|woman|person|lady|gentleman)|"
         r"(?:old|elderly|aged) (?:man|woman|person|lady|gentleman|people)|elderly|"
         r"like a grand(?:pa|ma|father|mother))\b", "old"),
        (r"\b(tired|tiredly|wearily|weary|exhausted|exhaustedly|sleepily|sleepy|fatigued|"
         r"worn out)\b", "tired"),
        (r"\b(actively|energetically|vigorously|energetic|lively|active|briskly|dynamically)\b",
         "active"),
        (r"\b(musically|rhythmically|to the music|to the beat|like in a musical|musical)\b",
         "musical"),
        (r"\b(like a giant|giant|lumbering|lumberingly|heavily)\b", "giant"),
        (r"\b(like a (?:thug|punk|gangster|delinquent|hoodlum|hooligan)|chimpira|swaggering|"
         r"with a swagger|menacingly|thuggishly)\b", "chimpira"),
    ]
]

# Manner words -> speed factor (locomotion only).
MANNER_SPEED: list[tuple[re.Pattern[str], float]] = [
    (re.compile(r"\b(slowly|leisurely|unhurriedly|carefully|cautiously|sluggishly)\b"), 0.7),
    (re.compile(r"\b(quickly|fast|swiftly|hastily|rapidly|speedily|in a hurry)\b"), 1.3),
]



def _pattern_words(patterns: Sequence[tuple[re.Pattern[str], object]]) -> frozenset[str]:
    """The single words the patterns match ('tired', 'happily'; not 'worn out')."""
    return frozenset(w for p, _ in patterns for w in re.findall(r"[a-z-]+", p.pattern) if p.fullmatch(w))


# Manner and style words: never verbs ("Tired, she walks back", "Furious, he storms off")
MANNER_WORDS: frozenset[str] = _pattern_words(STYLE_PATTERNS) | _pattern_words(MANNER_SPEED)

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

UNIT_SECONDS: dict[str, float] = {
    "second": 1.0, "seconds": 1.0, "sec": 1.0, "secs": 1.0, "s": 1.0, "minute": 60.0,
    "minutes": 60.0, "min": 60.0, "mins": 60.0, "hour": 3600.0, "hours": 3600.0, "hr": 3600.0,
    "hrs": 3600.0, "day": 86400.0, "days": 86400.0,
}
# Fixed phrases after "for" -> seconds.
VAGUE_DURATIONS: dict[tuple[str, ...], float] = {
    ("a_while",): 8.0, ("a", "moment"): 2.0, ("a", "bit"): 3.0, ("a", "little", "while"): 5.0,
    ("a", "long", "time"): 15.0, ("a", "long_while"): 15.0, ("some", "time"): 8.0,
    ("a", "short", "time"): 3.0, ("a", "few", "moments"): 4.0, ("a", "second"): 1.0,
}
BRIEF_WORDS = {"briefly": 1.5, "momentarily": 1.5, "shortly": 1.5}
REPEAT_WORDS = {"once": 1, "twice": 2, "thrice": 3}

START_WORDS = {"home", "start", "beginning", "started", "starting", "origin"}
ACTION_PLACE_PREPS = {"at", "by", "near", "next_to", "beside", "in_front_of", "on", "in", "under",
                      "inside", "behind", "around"}
NOT_DEST_PREPS = {"from", "past", "leaving", "leave", "left", "away", "behind", "around", "of"}
DEST_PREPS = {"to", "towards", "toward", "into", "onto", "reach", "reaches", "approach",
              "approaches", "visit", "visits", "enter", "enters", "for"}
DETERMINERS = {"the", "a", "an", "his", "her", "their", "its", "this", "that", "some", "my",
               "our", "your"}
