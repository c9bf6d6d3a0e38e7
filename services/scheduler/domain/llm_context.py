"""The LLM prompt fits the server's context: how large the context is, how many tokens a prompt
takes, which captions of the motion vocabulary and which places of the scene to send (only those
that share a word with the story: a small model reads a short prompt faster and picks from fewer
wrong names), and how many tokens the answer may take (by the story's length).

Context size: STORYMOTION_LLM_CONTEXT_TOKENS, else the server's own word for it (llama.cpp's
server: GET /props, `default_generation_settings.n_ctx`; GET {llm_url}/models, a model's
`meta.n_ctx`), else DEFAULT_CONTEXT_TOKENS (the context `make llm`'s server runs with:
llama-cpp-python's server says nothing of its context). Asked once per URL.

Prompt tokens: estimated conservatively from the UTF-8 bytes (ESTIMATE_BYTES_PER_TOKEN; BPE
tokenizers of English average about 4: SmolLM2's gave 4,123 tokens for the 17,447 characters
of a two-sentence story's prompt with a 432-caption vocabulary, 4.2 per token); only a
prompt whose estimate is over budget is counted by the server (llama-cpp-python 0.3.38,
`make llm`'s: POST /extras/tokenize/count; llama.cpp: POST /tokenize), where the server can.
The budget is the context less the answer's max tokens and TEMPLATE_TOKENS per message for
the chat template.
"""

from __future__ import annotations

import logging
import math
import re
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import httpx

log = logging.getLogger("storymotion.scheduler.llm")

DEFAULT_CONTEXT_TOKENS = 4096
ESTIMATE_BYTES_PER_TOKEN = 3.0  # conservative: real English BPE runs about 4 bytes per token
TEMPLATE_TOKENS = 16  # per chat message: role markers and separators of the chat template
_WORD = re.compile(r"[a-z]+")
# words that tie nothing to a motion or a place ("a person waves" is not near "a person walks")
STOP_WORDS = frozenset("a an the to and of with in on at by for from his her their its he she it they person someone "
                  "somebody man woman people then while is are one".split())
_STOP = STOP_WORDS
MAX_NEAR_CAPTIONS = 24  # captions sent at most: those sharing the most words with the story
ANSWER_BASE_TOKENS = 16  # the answer's '{"steps": [', ']}' and slack
STEP_TOKENS = 96  # one step of the answer: its fields and a quote of a few words (about 50-70 by SmolLM2's tokenizer)

_contexts: dict[str, tuple[int, str]] = {}  # llm_url -> (context tokens, where it came from)
_lock = threading.Lock()


def estimate_tokens(text: str) -> int:
    """A conservative token count of `text` (never below what BPE tokenizers of English give)."""
    return math.ceil(len(text.encode("utf-8")) / ESTIMATE_BYTES_PER_TOKEN)


def _root(llm_url: str) -> str:
    """The server's root URL from an OpenAI-style base (http://host:port/v1 -> http://host:port)."""
    return re.sub(r"/v1/?$", "", llm_url.rstrip("/"))


def server_context(client: httpx.Client, llm_url: str, configured: int | None, headers: dict,
                   timeout_s: float) -> tuple[int, str]:
    """(context tokens, where the figure came from) for the server at llm_url (cached per URL)."""
    if configured is not None:
        return configured, "STORYMOTION_LLM_CONTEXT_TOKENS"
    with _lock:
        if llm_url in _contexts:
            return _contexts[llm_url]
    found: tuple[int, str] | None = None
    probes: list[tuple[str, Callable[[dict], object]]] = [
        (_root(llm_url) + "/props", lambda j: (j.get("default_generation_settings") or {}).get("n_ctx")),
        (llm_url.rstrip("/") + "/models", lambda j: ((j.get("data") or [{}])[0].get("meta") or {}).get("n_ctx")),
    ]
    for url, read in probes:
        try:
            resp = client.get(url, headers=headers, timeout=timeout_s)
            value = read(resp.json()) if resp.status_code == 200 else None
        except Exception:  # noqa: BLE001 - a server without the route, or an answer of another shape
            value = None
        if isinstance(value, int) and value > 0:
            found = (value, f"the server ({url})")
            break
    if found is None:
        found = (DEFAULT_CONTEXT_TOKENS, f"the default {DEFAULT_CONTEXT_TOKENS} (the server does not say; "
                                         "set STORYMOTION_LLM_CONTEXT_TOKENS)")
    log.info("LLM context at %s: %d tokens, from %s", llm_url, *found)
    with _lock:
        _contexts[llm_url] = found
    return found


def server_token_count(client: httpx.Client, llm_url: str, text: str, headers: dict, timeout_s: float) -> int | None:
    """The server's own token count of `text`, where it offers one; None otherwise."""
    root = _root(llm_url)
    for url, body, read in (
        (root + "/extras/tokenize/count", {"input": text}, lambda j: j.get("count")),  # llama-cpp-python 0.3
        (root + "/tokenize", {"content": text}, lambda j: len(j["tokens"]) if "tokens" in j else None),  # llama.cpp
    ):
        try:
            resp = client.post(url, json=body, headers=headers, timeout=timeout_s)
            value = read(resp.json()) if resp.status_code == 200 else None
        except Exception:  # noqa: BLE001 - no such route, or another shape
            value = None
        if isinstance(value, int) and value >= 0:
            return value
    return None


def _words(text: str) -> set[str]:
    """Lower-case word stems (a plural or -ing/-ed ending off): 'waves', 'waving' -> 'wav';
    the words that tie nothing (_STOP) left out."""
    out = set()
    for w in _WORD.findall(text.lower()):
        if w in _STOP:
            continue
        for suffix in ("ing", "ed", "es", "s"):
            if len(w) > len(suffix) + 2 and w.endswith(suffix):
                w = w[: -len(suffix)]
                break
        out.add(w.rstrip("e") if len(w) > 3 else w)
    return out


def near_captions(story: str, captions: list[str], limit: int = MAX_NEAR_CAPTIONS) -> list[str]:
    """The captions that share a word stem with the story, nearest first, at most `limit`."""
    story_words = _words(story)
    return [c for c in rank_captions(story, captions) if _words(c) & story_words][:limit]


def near_places(story: str, places: list[tuple[str, list[str]]]) -> list[str]:
    """The names of the places (name, aliases) whose name or an alias shares a word stem with the
    story, in the scene's order."""
    story_words = _words(story)
    return [name for name, aliases in places if any(_words(n) & story_words for n in [name, *aliases])]


def max_steps(story: str) -> int:
    """The most steps an answer for `story` may list: two, and one per two words (a step is a
    verb with its words; 'bows three times' may be three bows)."""
    return min(2 + len(story.split()) // 2, 2000)


def answer_tokens(story: str, ceiling: int) -> int:
    """The answer's max tokens for `story`: room for max_steps(story) steps, at most `ceiling`
    (the setting): a model that loops stops there instead of at the setting's 1,024."""
    return min(ceiling, ANSWER_BASE_TOKENS + STEP_TOKENS * max_steps(story))


def rank_captions(story: str, captions: list[str]) -> list[str]:
    """`captions` nearest the story's words first (shared word stems over the square root of
    the caption's length), the rest in their own order."""
    story_words = _words(story)

    def score(item: tuple[int, str]) -> tuple[float, int]:
        i, caption = item
        words = _words(caption)
        return (-len(words & story_words) / math.sqrt(max(len(words), 1)), i)

    return [c for _, c in sorted(enumerate(captions), key=score)]


def largest_fitting(count: int, fits: Callable[[int], bool]) -> int:
    """The largest n in [0, count] with fits(n) (fits is monotone: true up to some n); -1 if none."""
    if not fits(0):
        return -1
    lo, hi = 0, count
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if fits(mid):
            lo = mid
        else:
            hi = mid - 1
    return lo
