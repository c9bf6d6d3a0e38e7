"""The motion vocabulary the scheduler speaks: contents, styles, gaits, speeds, default durations.

Contents and styles are the Bandai Namco Research motion datasets' labels (dataset-1 and -2).
Canonical style names are dataset-1's; dataset-2's synonyms map onto them (`STYLE_ALIASES`).
`segment_text` turns (action, style) into the clip caption for that pair
(`motiondb.captions.captions_for`): one phrase table for plans and clips, so a segment's
text is exactly the caption of the clips that show it.
"""

from __future__ import annotations

from motiondb.captions import CONTENT_PHRASES, STYLE_PHRASES, captions_for

LOCOMOTION_ACTIONS: tuple[str, ...] = (
    "walk", "run", "dash", "walk-back", "walk-left", "walk-right", "walk-turn-left", "walk-turn-right",
)
GESTURE_ACTIONS: tuple[str, ...] = (
    "bow", "bye", "guide", "byebye", "respond", "call", "punch", "kick", "slash",
    "dance-long", "dance-short", "wave-both-hands", "wave-left-hand", "wave-right-hand",
    "raise-up-both-hands", "raise-up-left-hand", "raise-up-right-hand",
)
ALL_ACTIONS: tuple[str, ...] = LOCOMOTION_ACTIONS + GESTURE_ACTIONS

STYLES: tuple[str, ...] = (
    "normal", "happy", "sad", "angry", "proud", "not-confident", "masculinity", "feminine",
    "childish", "old", "tired", "active", "musical", "giant", "chimpira",
)
# Dataset-2 (and common) spellings -> canonical dataset-1 names.
STYLE_ALIASES: dict[str, str] = {
    "masculine": "masculinity", "youthful": "childish", "elderly": "old", "exhausted": "tired",
}

# Gait of each locomotion content and its base ground speed, metres/second.
GAIT_OF: dict[str, str] = {
    "walk": "walk", "run": "run", "dash": "dash", "walk-back": "walk", "walk-left": "walk",
    "walk-right": "walk", "walk-turn-left": "walk", "walk-turn-right": "walk",
}
BASE_SPEED_MPS: dict[str, float] = {
    "walk": 1.3, "run": 3.0, "dash": 5.0, "walk-back": 0.9, "walk-left": 0.8, "walk-right": 0.8,
    "walk-turn-left": 1.1, "walk-turn-right": 1.1,
}
# Style speed factors (old people walk slower, active ones faster); unlisted styles: 1.0.
STYLE_SPEED_FACTOR: dict[str, float] = {
    "old": 0.7, "tired": 0.75, "sad": 0.8, "not-confident": 0.85, "giant": 0.85, "happy": 1.1,
    "active": 1.15, "angry": 1.1, "childish": 1.05, "chimpira": 0.95,
}
# Heading change of the turning walks over a segment, degrees (+ = left: facing +Z, the
# character's left is +X, heading 90); their clips turn about 90 degrees in 6 m.
TURN_DEG: dict[str, float] = {"walk-turn-left": 90.0, "walk-turn-right": -90.0}
# Facing relative to the direction of travel, degrees, per locomotion content.
FACING_OFFSET_DEG: dict[str, float] = {"walk-back": 180.0, "walk-left": -90.0, "walk-right": 90.0}

# Default duration of each gesture, seconds, when the story states none.
DEFAULT_ACTION_S: dict[str, float] = {
    "bow": 2.5, "bye": 2.5, "byebye": 3.0, "guide": 3.0, "respond": 2.5, "call": 3.0,
    "punch": 2.0, "kick": 2.0, "slash": 2.5, "dance-long": 15.0, "dance-short": 6.0,
    "wave-both-hands": 3.0, "wave-left-hand": 3.0, "wave-right-hand": 3.0,
    "raise-up-both-hands": 2.5, "raise-up-left-hand": 2.5, "raise-up-right-hand": 2.5,
}
DEFAULT_WANDER_S = 5.0
DEFAULT_STAND_S = 3.0  # "stands still" without a stated duration, seconds
DEFAULT_MOVE_S = 3.0  # "walks forward" without a distance: this long at the gait's pace, seconds
# Step length per locomotion content, metres, when the database measured none (GaitSpeed.step_m):
# typical adult values (a walk's step about 0.7 m, a run's 1.2 m)
STEP_LENGTH_M: dict[str, float] = {
    "walk": 0.7, "run": 1.2, "dash": 1.6, "walk-back": 0.5, "walk-left": 0.45, "walk-right": 0.45,
    "walk-turn-left": 0.6, "walk-turn-right": 0.6,
}  # "walks around" / "waits" without a stated duration, seconds

def canonical_style(name: str | None) -> str | None:
    """Canonical style name for `name` (case-insensitive, synonyms folded); None if unknown."""
    if name is None:
        return None
    key = name.strip().lower().replace(" ", "-").replace("_", "-")
    key = STYLE_ALIASES.get(key, key)
    return key if key in STYLES else None


def segment_text(action: str, style: str | None) -> str:
    """The clip caption for an action in a style, most specific first:
    ('walk', 'old') -> 'walk like an old person', ('walk-back', 'not-confident') ->
    'walk backwards timidly', ('bow', None) -> 'bow'. Canonical style names and dataset-2
    spellings (elderly, exhausted, ...) are both accepted."""
    style = style or "normal"
    if action in CONTENT_PHRASES and style in STYLE_PHRASES:
        return captions_for(action, style)[0]
    # a label the caption table lacks (none today: tests/scheduler checks every action and
    # style has captions) still gets readable words
    phrase = CONTENT_PHRASES[action][0] if action in CONTENT_PHRASES else action.replace("-", " ")
    adverb = STYLE_PHRASES[style][0] if style in STYLE_PHRASES else style.replace("-", " ")
    return f"{phrase} {adverb}".strip()


def vocabulary_captions() -> list[str]:
    """Built-in caption list: every (content, style) phrase; what the LLM prompt shows by default."""
    return [segment_text(a, None) for a in ALL_ACTIONS] + [
        segment_text("walk", s) for s in STYLES if s != "normal"
    ]
