"""Word lists of the place readers (story_reader.py): styles, farewells, negations, prepositions and
the durations said in words, and the readers of a clause's style and speed words (style_of,
speed_factor). The words of motion (verbs, directions, speeds, units) are the grammar of
motion's (motion_grammar.py)."""

from __future__ import annotations

import re
from collections.abc import Sequence

from services.scheduler.domain import motion_grammar as mg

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

def _pattern_words(patterns: Sequence[tuple[re.Pattern[str], object]]) -> frozenset[str]:
    """The single words the patterns match ('tired', 'happily'; not 'worn out')."""
    return frozenset(w for p, _ in patterns for w in re.findall(r"[a-z-]+", p.pattern) if p.fullmatch(w))


# Manner and style words: never verbs ("Tired, she walks back", "Furious, he storms off")
MANNER_WORDS: frozenset[str] = _pattern_words(STYLE_PATTERNS) | (frozenset(mg.SPEED_WORDS) - {"hurry"})

# Fixed phrases after "for" -> seconds (quantities.py reads them).
VAGUE_DURATIONS: dict[tuple[str, ...], float] = {
    ("a", "while"): 8.0, ("a", "moment"): 2.0, ("a", "bit"): 3.0, ("a", "little", "while"): 5.0,
    ("a", "long", "time"): 15.0, ("a", "long", "while"): 15.0, ("some", "time"): 8.0,
    ("a", "short", "time"): 3.0, ("a", "few", "moments"): 4.0, ("a", "second"): 1.0,
}
BRIEF_WORDS = {"briefly": 1.5, "momentarily": 1.5, "shortly": 1.5}

START_WORDS = {"home", "start", "beginning", "started", "starting", "origin"}
ACTION_PLACE_PREPS = {"at", "by", "near", "next_to", "beside", "in_front_of", "on", "in", "under",
                      "inside", "behind", "around"}
NOT_DEST_PREPS = {"from", "past", "leaving", "leave", "left", "away", "behind", "around", "of"}
DEST_PREPS = {"to", "towards", "toward", "into", "onto", "reach", "reaches", "approach",
              "approaches", "visit", "visits", "enter", "enters", "for"}
DETERMINERS = {"the", "a", "an", "his", "her", "their", "its", "this", "that", "some", "my",
               "our", "your"}


def style_of(text: str) -> str | None:
    """The style of the first style word of (lower-case) text, None when it says none."""
    best: tuple[int, str] | None = None
    for pat, style in STYLE_PATTERNS:
        m = pat.search(text)
        if m and (best is None or m.start() < best[0]):
            best = (m.start(), style)
    return best[1] if best else None


def speed_factor(tokens: list[str]) -> float:
    """The factor of the first speed word of a clause ("slowly", "very quickly", "in a hurry")."""
    for i, tok in enumerate(tokens):
        if tok in mg.SPEED_WORDS:
            very = i > 0 and tokens[i - 1] in mg.INTENSIFIERS and tok in mg.VERY_SPEED
            return mg.VERY_SPEED[tok] if very else mg.SPEED_WORDS[tok]
    return 1.0


def pronoun_destination(after: Sequence[str]) -> bool:
    """"to it", "towards them": a walk to the place named before."""
    for i, tok in enumerate(after[:-1]):
        if tok in ("to", "towards", "toward", "into") and after[i + 1] in ("it", "them", "that"):
            return True
    return False


def says_start(after: Sequence[str]) -> bool:
    """"home", "to where he started", "back to the start": a walk to where the story began."""
    s = set(after)
    return bool(s & {"home"}) or ("where" in s and bool(s & {"started", "began", "start"})) or (
        bool(s & {"start", "beginning", "starting", "origin"})
        and bool(s & {"to", "towards", "toward", "the"})
    )
