"""The LLM prompt fits the server's context (services/scheduler/domain/llm_context.py): a
two-sentence story with a database-sized vocabulary (432 captions) sent whole is a 4,123-token prompt,
over `make llm`'s 4,096-token server, where every call would be a 400 and the embedded parser
would take over.
Against a local server that states its context (/props, llama.cpp) and counts tokens
(/extras/tokenize/count, llama-cpp-python), or neither: the prompt fits the context less the answer's
tokens, only the captions near the story's words are sent (nearest first, as many as fit), and a
prompt that cannot fit is a plan warning naming the context size, with no chat request sent."""

from __future__ import annotations

import json
from contextlib import ExitStack

import pytest

from proto.v1.plan import Scene
from services.scheduler.domain import Scheduler
from services.scheduler.domain.llm import fit_prompt
from services.scheduler.domain.llm_context import (
    MAX_NEAR_CAPTIONS,
    _contexts,
    answer_tokens,
    estimate_tokens,
    near_captions,
    rank_captions,
)
from services.scheduler.domain.vocabulary import vocabulary_captions
from services.scheduler.settings import SchedulerSettings
from tests.chat_stub import ChatServer, JsonHandler, running

STORY = "She walks to the fountain, then she bows."  # the story of tests/scheduler/test_llm_real.py
ANSWER = {"steps": [{"quote": ["walks", "to", "the", "fountain"], "do": "walk", "way": "none", "place": "fountain",
                     "amounts": [], "pace": "normal", "style": None, "while": None},
                    {"quote": ["bows"], "do": "bow", "amounts": [], "style": None}]}
# a database-sized vocabulary: the built-in captions, 300 of a studio's own near the story's words
# and 100 that share none of them
VOCABULARY = (list(vocabulary_captions())
              + [f"a person walks in studio style number {i}, then bows" for i in range(300)]
              + [f"a person performs studio move number {i} with flair" for i in range(100)])


class Server(ChatServer):
    def __init__(self, n_ctx: int | None, counts: bool) -> None:
        super().__init__(_Handler)
        self.n_ctx, self.counts = n_ctx, counts
        self.chats: list[dict] = []


def real_count(text: str) -> int:
    """The fake server's tokenizer: 4 bytes a token (what BPE gives for English)."""
    return len(text.encode()) // 4


class _Handler(JsonHandler):
    server: Server

    def do_GET(self) -> None:
        if self.path == "/props" and self.server.n_ctx is not None:
            return self._send(200, {"default_generation_settings": {"n_ctx": self.server.n_ctx}})
        self._send(404, {"error": "not found"})

    def do_POST(self) -> None:
        body = self.read_json()
        if self.path == "/extras/tokenize/count" and self.server.counts:
            return self._send(200, {"count": real_count(body["input"])})
        if self.path != "/v1/chat/completions":
            return self._send(404, {"error": "not found"})
        self.server.chats.append(body)
        prompt = "\n".join(m["content"] for m in body["messages"])
        limit = self.server.n_ctx or 4096
        if real_count(prompt) + body.get("max_tokens", 0) > limit:  # as llama.cpp answers an overlong prompt
            return self._send(400, {"error": {"message": f"requested tokens exceed context window of {limit}"}})
        self._send(200, {"choices": [{"index": 0, "message": {"role": "assistant", "content": json.dumps(ANSWER)}}]})


@pytest.fixture()
def serve():
    with ExitStack() as stack:
        def start(n_ctx: int | None, counts: bool) -> Server:
            return stack.enter_context(running(Server(n_ctx, counts)))

        yield start
    _contexts.clear()


def _settings(server: Server, **kw) -> SchedulerSettings:
    return SchedulerSettings(llm_url=server.url, llm_model="m", llm_dialect="openai", llm_timeout_s=5.0, **kw)


def test_the_issue_story_fits_a_4096_context_and_plans_by_llm(serve, park) -> None:
    server = serve(4096, counts=False)
    plan = Scheduler(_settings(server)).plan(STORY, park, backend="llm", vocabulary=VOCABULARY)
    assert plan.backend == "llm" and not any("LLM backend" in w for w in plan.warnings), plan.warnings
    (chat,) = server.chats
    prompt = "\n".join(m["content"] for m in chat["messages"])
    assert estimate_tokens(prompt) + 1024 <= 4096  # the conservative estimate fits, so the real count does
    # the captions near the story's words are the ones sent, at most MAX_NEAR_CAPTIONS
    assert "studio style number 0" in prompt and "flair" not in prompt
    assert prompt.count("studio style") <= MAX_NEAR_CAPTIONS
    assert chat["max_tokens"] == answer_tokens(STORY, 1024) < 1024
    assert estimate_tokens(prompt) < 1500  # the whole prompt, not a context's worth of captions


def test_captions_nearest_the_story_go_first() -> None:
    captions = ["a person runs", "a person bows deeply", "someone waving", "a person sits"]
    ranked = rank_captions("He waves and then bows to the crowd.", captions)
    assert set(ranked[:2]) == {"a person bows deeply", "someone waving"}
    assert ranked[2:] == ["a person runs", "a person sits"]  # the rest keep their order
    # only those sharing a word that says something ("a person" ties nothing)
    assert set(near_captions("A person waves and then bows.", captions)) == {"a person bows deeply", "someone waving"}


def test_the_server_context_and_token_count_are_used(serve, park) -> None:
    server = serve(1800, counts=True)  # a small context: not every near caption fits
    client = Scheduler(_settings(server))._client()
    fit = fit_prompt(STORY, Scene.model_validate(park), VOCABULARY, _settings(server), client, {})
    assert fit.context == 1800 and "/props" in fit.context_from and fit.counted_by == "server"
    assert fit.tokens + fit.answer_tokens <= 1800 and 0 < len(fit.sent) < fit.captions_total
    # the server's count (4 bytes a token) lets more captions in than the 3-byte estimate would
    scene = Scene.model_validate(park)
    estimated = fit_prompt(STORY, scene, VOCABULARY, _settings(serve(1800, counts=False)), client, {})
    assert estimated.counted_by == "estimate" and len(estimated.sent) < len(fit.sent)


def test_a_setting_gives_the_context_of_a_server_that_does_not_say(serve, park) -> None:
    server = serve(None, counts=False)
    settings = _settings(server, llm_context_tokens=3000)
    fit = fit_prompt(STORY, Scene.model_validate(park), VOCABULARY, settings, Scheduler(settings)._client(), {})
    assert fit.context == 3000 and fit.context_from == "STORYMOTION_LLM_CONTEXT_TOKENS"
    assert fit.tokens + fit.answer_tokens <= 3000
    client = Scheduler(settings)._client()
    default = fit_prompt(STORY, Scene.model_validate(park), VOCABULARY, _settings(server), client, {})
    assert default.context == 4096 and "does not say" in default.context_from


def test_a_prompt_that_cannot_fit_is_a_warning_naming_the_context(serve, park) -> None:
    server = serve(1200, counts=False)
    plan = Scheduler(_settings(server)).plan(STORY, park, backend="llm", vocabulary=VOCABULARY)
    assert plan.backend == "rules" and server.chats == []  # nothing sent that the server must refuse
    (warning,) = [w for w in plan.warnings if "LLM backend" in w]
    assert "1200-token context" in warning and f"{answer_tokens(STORY, 1024)} for the answer" in warning
