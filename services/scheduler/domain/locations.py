"""Matching the story's place phrases to scene locations: case, articles, plurals, near-misses."""

from __future__ import annotations

import copy
import difflib
import functools
import re
from dataclasses import dataclass

from proto.v1.plan import Scene

ARTICLES = frozenset(
    "the a an his her their its this that these those our my your some one".split()
)
_WORD = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")
NEAR_MISS_CUTOFF = 0.8  # difflib ratio at or above which a misspelt name is accepted (warned)


@functools.lru_cache(maxsize=8192)
def singular(word: str) -> str:
    """Crude English singular: benches -> bench, trees -> tree, stairs -> stair."""
    if len(word) > 4 and word.endswith("ies"):
        return word[:-3] + "y"
    if len(word) > 4 and word.endswith(("ches", "shes", "sses", "xes")):
        return word[:-2]
    if len(word) > 3 and word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def name_tokens(text: str) -> list[str]:
    """Lower-case singular word tokens with articles removed."""
    return [singular(w) for w in _WORD.findall(text.lower()) if w not in ARTICLES]


def normalize_name(text: str) -> str:
    return " ".join(name_tokens(text))


@dataclass(frozen=True)
class LocationMatch:
    name: str  # canonical location name
    warning: str | None  # set when the phrase was a near-miss


class LocationIndex:
    """All names and aliases of a scene's locations, normalised, for lookup in story text."""

    def __init__(self, scene: Scene) -> None:
        self.names = [loc.name for loc in scene.locations]
        # words naming the scene itself ("into the park", "across the square")
        self.scene_words = set(name_tokens(scene.name)) | {
            "park", "square", "plaza", "scene", "area", "place", "room", "world", "street", "city"
        }
        self._by_key: dict[tuple[str, ...], str] = {}
        for loc in scene.locations:
            for text in [loc.name, *loc.aliases]:
                key = tuple(name_tokens(text))
                if key:
                    self._by_key[key] = loc.name
        self._derive_lookups()

    def _derive_lookups(self) -> None:
        """The lookups `find` and `match` use, derived from _by_key."""
        self._lengths = sorted({len(k) for k in self._by_key}, reverse=True)
        self._firsts = {k[0] for k in self._by_key}  # most story words start no name: skipped at once
        self._flat = {" ".join(k): v for k, v in self._by_key.items()}

    def with_aliases(self, aliases: dict[str, str]) -> LocationIndex:
        """This index with more phrases naming locations ({phrase: canonical name}): a story's
        misspelt names ("fountian") read as the names they were taken to mean."""
        out = copy.copy(self)
        out._by_key = dict(self._by_key)
        for phrase, name in aliases.items():
            key = tuple(name_tokens(phrase))
            if key:
                out._by_key.setdefault(key, name)
        out._derive_lookups()
        return out

    def find(self, tokens: list[str]) -> tuple[str, int, int] | None:
        """First (leftmost, then longest) exact name occurrence in normalised tokens.

        Returns (canonical name, start, end) token indices, or None.
        """
        for i in range(len(tokens)):
            if tokens[i] not in self._firsts:
                continue
            for n in self._lengths:
                if i + n <= len(tokens):
                    name = self._by_key.get(tuple(tokens[i : i + n]))
                    if name is not None:
                        return name, i, i + n
        return None

    def char_spans(self, text: str) -> list[tuple[int, int]]:
        """[start, end) in `text` of each location name it says, left to right, not overlapping
        (the words of the name, its article left out): "to the bike rack" -> the span of 'bike rack'."""
        return [(a, b) for _, a, b in self.named_spans(text)]

    def named_spans(self, text: str) -> list[tuple[str, int, int]]:
        """(canonical name, start, end) of each char_spans span."""
        words = [(m.start(), m.end()) for m in _WORD.finditer(text.lower()) if m.group(0) not in ARTICLES]
        norm = [singular(text[a:b].lower()) for a, b in words]
        out: list[tuple[str, int, int]] = []
        i = 0
        while i < len(norm):
            hit = self.find(norm[i:])
            if hit is None:
                break
            name, s, e = hit
            out.append((name, words[i + s][0], words[i + e - 1][1]))
            i += e
        return out

    def without_names(self, text: str) -> str:
        """`text` with each location name it says (char_spans) replaced by a space."""
        for a, b in reversed(self.char_spans(text)):
            text = text[:a] + " " + text[b:]
        return text

    def match(self, phrase: str) -> LocationMatch | None:
        """Exact or near-miss match of a whole phrase; None when nothing is close enough."""
        key = normalize_name(phrase)
        if not key:
            return None
        if key in self._flat:
            return LocationMatch(self._flat[key], None)
        close = difflib.get_close_matches(key, list(self._flat), n=1, cutoff=NEAR_MISS_CUTOFF)
        if close:
            name = self._flat[close[0]]
            return LocationMatch(name, f"'{phrase.strip()}' taken to mean location '{name}'.")
        return None

    def nearest(self, phrase: str) -> str | None:
        """The canonical name most similar to `phrase` (for error messages)."""
        key = normalize_name(phrase)
        close = difflib.get_close_matches(key, list(self._flat), n=1, cutoff=0.0)
        return self._flat[close[0]] if close else None
