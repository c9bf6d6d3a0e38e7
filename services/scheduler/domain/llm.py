"""LLM backend: a chat endpoint turns the story into Steps.

The answer is constrained to a JSON schema built from the story's own words and the
vocabulary (llm_answer.py: a step quotes the story's words, names its motion from a list, takes
its numbers and units from the story's words), in the structured-output dialect the server
speaks (llm_dialects.py: OpenAI `json_schema`, llama.cpp `json_object` + `schema`, Ollama
`format`; STORYMOTION_LLM_DIALECT, or `auto`: tried in that order, the first one the server does
not refuse is kept for the URL). The answer is read against the scene and the limits
(llm_answer.AnswerReader) and asked again once with what was wrong. Any failure (no URL, a
refusal of every dialect, an HTTP error, a timeout, twice-invalid output) raises LLMFailure
saying which; the Scheduler then uses the rules parser and says so (Plan.backend 'rules' and a
warning). A number of the story over a limit is refused as the rules refuse it.
The prompt is short and fits the server's context (llm_context, llm_prompt): a fixed part first
(the instructions and a few worked examples: a server that keeps the previous prompt's prefix,
as llama.cpp's does, reads it once), then only the places and captions that share a word with
the story, then the story; the answer's max tokens follow the story's length. A prompt that
cannot fit the context (its size asked of the server or set) is an LLMFailure naming the
context size (the plan then says so in its warnings).
The story is passed as quoted data: it can only select among its own words, known locations,
contents and styles, and amounts are bounded by the settings.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

from proto.v1.plan import Scene
from services.scheduler.domain.llm_answer import AnswerReader, Reading, answer_schema, custom_captions, quote_spans
from services.scheduler.domain.llm_context import (
    TEMPLATE_TOKENS,
    answer_tokens,
    estimate_tokens,
    largest_fitting,
    max_steps,
    near_captions,
    server_context,
    server_token_count,
)
from services.scheduler.domain.llm_dialects import DIALECTS, answer_content, is_refusal, request_for
from services.scheduler.domain.llm_prompt import build_messages, places_at, story_places
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.vocabulary import vocabulary_captions
from services.scheduler.settings import SchedulerSettings

if TYPE_CHECKING:
    import httpx


log = logging.getLogger("storymotion.scheduler.llm")

__all__ = ["LLMFailure", "PromptFit", "Reading", "fit_prompt", "llm_steps", "quote_spans"]


class LLMFailure(Exception):
    """The LLM backend gave no usable answer. The message is ours (it reaches the plan's
    warnings, so clients); `detail` is the other system's text (its error body, which can echo
    part of a key, or a validation error quoting its answer): logged, never sent."""

    def __init__(self, message: str, detail: str | None = None, of_story: bool = False) -> None:
        super().__init__(message)
        self.detail = detail
        # the failure is this story's (a bad answer, a prompt too long), not the server's: another
        # story may still get an answer
        self.of_story = of_story


@dataclass(frozen=True)
class PromptFit:
    """The messages sent and how they fit the server's context (llm_context)."""

    messages: list[dict]
    sent: list[str]  # the captions listed, nearest the story's words first
    captions_total: int  # the captions near the story's words (those that could be sent)
    tokens: int
    counted_by: str  # "estimate" or "server"
    context: int
    context_from: str
    places: list[str]  # the location names listed
    answer_tokens: int  # the answer's max tokens


def fit_prompt(story: str, scene: Scene, vocabulary: list[str] | None, settings: SchedulerSettings,
               client: httpx.Client, headers: dict) -> PromptFit:
    """The prompt with the captions near the story's words, as many of them as fit the server's
    context less the answer's max tokens (nearest first); LLMFailure naming the context size
    when not even the instructions, the places and the story fit."""
    assert settings.llm_url is not None
    context, where = server_context(client, settings.llm_url, settings.llm_context_tokens, headers,
                                    settings.llm_timeout_s)
    answer = answer_tokens(story, settings.llm_max_tokens)
    budget = context - answer
    ranked = near_captions(story, list(vocabulary or vocabulary_captions()))
    places = story_places(story, scene)

    def messages(n: int) -> list[dict]:
        return build_messages(story, scene, vocabulary, ranked[:n], places)

    def tokens(n: int, server: bool) -> int | None:
        m = messages(n)
        text = "\n".join(x["content"] for x in m)
        count = server_token_count(client, settings.llm_url or "", text, headers, settings.llm_timeout_s) if server \
            else estimate_tokens(text)
        return None if count is None else count + TEMPLATE_TOKENS * len(m)

    counted_by = "estimate"
    n = largest_fitting(len(ranked), lambda k: (tokens(k, False) or 0) <= budget)
    if n < len(ranked) and tokens(len(ranked), True) is not None:  # the estimate is over: ask the server
        counted_by = "server"
        n = largest_fitting(len(ranked), lambda k: (tokens(k, True) or 0) <= budget)
    used = tokens(max(n, 0), counted_by == "server") or 0
    if n < 0:
        message = (f"the prompt takes {used} tokens ({counted_by}) even without captions, over the LLM server's "
                   f"{context}-token context (from {where}) less {answer} for the answer")
        log.warning("%s", message)
        raise LLMFailure(message, of_story=True)
    if n < len(ranked):
        log.info("LLM prompt: %d of %d captions (nearest the story) fit the %d-token context less %d for the answer "
                 "(%d tokens, %s)", n, len(ranked), context, answer, used, counted_by)
    return PromptFit(messages(n), ranked[:n], len(ranked), used, counted_by, context, where, places, answer)


def llm_steps(
    story: str, scene: Scene, settings: SchedulerSettings, client: httpx.Client, vocabulary: list[str] | None = None,
    dialects: dict[str, str] | None = None,
) -> Reading:
    """Ask the LLM for the story's steps (and what of its answer the plan does otherwise);
    raises LLMFailure when no valid answer comes.

    `dialects`: url -> the dialect found for it (the Scheduler keeps it across plans)."""
    import httpx  # here, not at the top: a rules plan needs no HTTP client (CLI start)

    if not settings.llm_url:
        raise LLMFailure("STORYMOTION_LLM_URL is not set")
    dialects = dialects if dialects is not None else {}
    headers = {}
    if settings.llm_api_key is not None:
        headers["Authorization"] = f"Bearer {settings.llm_api_key.get_secret_value()}"
    fit = fit_prompt(story, scene, vocabulary, settings, client, headers)
    sent = fit.sent if vocabulary else None  # the custom captions the prompt lists are the ones allowed
    captions = custom_captions(sent)
    schema = answer_schema(story, fit.places, captions, max_steps(story), places_at(story, scene),
                           LocationIndex(scene).without_names(story))
    reader = AnswerReader(story, scene, MotionLimits(settings.scheduler_max_step_s), captions)
    messages = fit.messages
    chosen = settings.llm_dialect if settings.llm_dialect != "auto" else dialects.get(settings.llm_url)
    candidates = [chosen] if chosen else list(DIALECTS)
    refused: list[str] = []
    last_error = "no answer"
    attempt = 0
    while attempt < 2 and candidates:
        dialect = candidates[0]
        url, body = request_for(dialect, settings.llm_url, settings.llm_model, messages, schema,
                                fit.answer_tokens)
        try:
            resp = client.post(url, json=body, headers=headers, timeout=settings.llm_timeout_s)
        except httpx.TimeoutException as exc:
            raise LLMFailure(f"timed out after {settings.llm_timeout_s:g} s") from exc
        except httpx.HTTPError as exc:
            raise LLMFailure(f"request failed: {type(exc).__name__}") from exc
        if resp.status_code != 200:
            if is_refusal(dialect, resp.status_code, resp.text) and settings.llm_dialect == "auto" and not chosen:
                refused.append(f"{dialect} (HTTP {resp.status_code})")
                candidates.pop(0)
                continue
            why = "refused the " + dialect + " structured-output form" if is_refusal(
                dialect, resp.status_code, resp.text) else "error"
            raise LLMFailure(f"HTTP {resp.status_code} from the LLM endpoint ({why})", detail=resp.text[:160])
        dialects[settings.llm_url] = dialect
        candidates = [dialect]
        attempt += 1
        content = ""
        try:
            content = answer_content(dialect, resp.json())
            return reader.read(json.loads(content))
        except ValueError as exc:  # json.JSONDecodeError and llm_answer.AnswerError are ValueErrors
            last_error = str(exc).splitlines()[0][:200]
            messages = messages + [
                {"role": "assistant", "content": content[:4000]},
                {
                    "role": "user",
                    "content": f"That answer was invalid ({last_error}). Answer "
                    "again with JSON that follows the schema exactly.",
                },
            ]
    if not candidates:
        raise LLMFailure(f"the endpoint refused every structured-output dialect: {', '.join(refused)}")
    raise LLMFailure("invalid output twice (a bad answer, not a refused dialect)", detail=last_error, of_story=True)
