"""Where a clause names scene locations: mentions as token spans and the mask of words that
belong to a name (never read as verbs: "the old bench", "the swings")."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from services.scheduler.domain.locations import ARTICLES, LocationIndex, singular

Mention = tuple[str, int, int]  # (canonical name, first token, one past the last token)


def token_word(text: str) -> str:
    """A parse token's text as location names are matched: lower case, a typographic apostrophe plain."""
    return text.lower().replace("\u2019", "'")


def normalized(tokens: Sequence[str], lo: int, hi: int) -> tuple[list[str], list[int]]:
    """tokens[lo:hi] without articles, singular, and each one's index in `tokens`."""
    norm, where = [], []
    for j in range(lo, hi):
        if tokens[j] in ARTICLES:
            continue
        norm.append(singular(tokens[j]))
        where.append(j)
    return norm, where


class Mentions:
    """Location mentions in clauses of one story, for one scene's LocationIndex."""

    def __init__(self, index: LocationIndex) -> None:
        self.index = index
        self._mask_cache: dict[tuple[str, ...], list[bool]] = {}

    def spans(self, tokens: Sequence[str], lo: int, hi: int) -> list[Mention]:
        """Location mentions in tokens[lo:hi], left to right."""
        norm, where = normalized(tokens, lo, hi)
        return [(name, where[a], where[b - 1] + 1) for name, a, b in self._hits(norm)]

    def _hits(self, norm: list[str]) -> Iterator[tuple[str, int, int]]:
        """(name, start, end) in `norm` of each location name, left to right, not overlapping."""
        i = 0
        while i < len(norm):
            hit = self.index.find(norm[i:])
            if hit is None:
                return
            name, s, e = hit
            yield name, i + s, i + e
            i += e

    def mask(self, tokens: Sequence[str]) -> list[bool]:
        """Per token: True when it is part of a location name mention (cached per clause, as
        verb spotting and style reading ask for the same clause several times)."""
        key = tuple(tokens)
        hit = self._mask_cache.get(key)
        if hit is None:
            hit = self._mask_cache[key] = self._compute_mask(tokens)
        return hit

    def _compute_mask(self, tokens: Sequence[str]) -> list[bool]:
        norm, where = normalized(tokens, 0, len(tokens))
        mask = [False] * len(tokens)
        for _, a, b in self._hits(norm):
            for j in range(a, b):
                mask[where[j]] = True
        return mask

