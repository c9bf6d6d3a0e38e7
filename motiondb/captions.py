"""Plain-English captions for clips, from their content and style labels.

A story says "an old man walks to the bench" or "she waves her right hand happily"; captions
are written the same way so that sentence embeddings of story clauses land near them.
"""

from __future__ import annotations

# content label -> (imperative phrase, third-person phrase)
CONTENT_PHRASES: dict[str, tuple[str, str]] = {
    "walk": ("walk", "walks"),
    "run": ("run", "runs"),
    "dash": ("dash", "sprints"),
    "walk-back": ("walk backwards", "walks backwards"),
    "walk-left": ("walk sideways to the left", "steps sideways to the left"),
    "walk-right": ("walk sideways to the right", "steps sideways to the right"),
    "walk-turn-left": ("walk and turn left", "walks and turns left"),
    "walk-turn-right": ("walk and turn right", "walks and turns right"),
    "bow": ("bow", "bows"),
    "bye": ("wave goodbye", "waves goodbye"),
    "byebye": ("wave goodbye with both hands", "waves goodbye with both hands"),
    "guide": ("point the way", "guides someone, pointing the way"),
    "respond": ("respond with a nod", "responds to someone"),
    "call": ("call someone over", "beckons someone over"),
    "punch": ("punch", "throws a punch"),
    "kick": ("kick", "kicks"),
    "slash": ("slash with a sword", "slashes with a sword"),
    "dance-long": ("dance", "dances"),
    "dance-short": ("dance briefly", "dances a short dance"),
    "wave-both-hands": ("wave both hands", "waves both hands"),
    "wave-left-hand": ("wave the left hand", "waves the left hand"),
    "wave-right-hand": ("wave the right hand", "waves the right hand"),
    "raise-up-both-hands": ("raise both hands", "raises both hands"),
    "raise-up-left-hand": ("raise the left hand", "raises the left hand"),
    "raise-up-right-hand": ("raise the right hand", "raises the right hand"),
}

# style label -> (manner adverb phrase or "", person noun phrase)
STYLE_PHRASES: dict[str, tuple[str, str]] = {
    "normal": ("", "a person"),
    "happy": ("happily", "a happy person"),
    "sad": ("sadly", "a sad person"),
    "angry": ("angrily", "an angry person"),
    "proud": ("proudly", "a proud person"),
    "not-confident": ("timidly", "a shy person"),
    "masculinity": ("in a masculine way", "a masculine man"),
    "masculine": ("in a masculine way", "a masculine man"),
    "feminine": ("in a feminine way", "a feminine woman"),
    "childish": ("childishly", "a child"),
    "youthful": ("youthfully", "a young person"),
    "old": ("like an old person", "an old person"),
    "elderly": ("like an old person", "an old person"),
    "tired": ("tiredly", "a tired person"),
    "exhausted": ("wearily", "an exhausted person"),
    "active": ("energetically", "an energetic person"),
    "musical": ("rhythmically", "a person in a musical"),
    "giant": ("heavily, like a giant", "a giant"),
    "chimpira": ("like a thug", "a thug"),
}


def captions_for(content: str, style: str) -> list[str]:
    """Captions for one clip, most specific first, e.g. ['walk happily', 'a happy person walks', 'walk']."""
    if content not in CONTENT_PHRASES:
        raise KeyError(f"unknown content label {content!r}")
    if style not in STYLE_PHRASES:
        raise KeyError(f"unknown style label {style!r}")
    verb, third = CONTENT_PHRASES[content]
    adverb, person = STYLE_PHRASES[style]
    if not adverb:
        return [verb, f"{person} {third}"]
    return [f"{verb} {adverb}", f"{person} {third}", verb]
