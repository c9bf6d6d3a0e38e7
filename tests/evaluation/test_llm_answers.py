"""The LLM answers kept on disk (evaluation.llm_answers) for the language benchmark with the LLM
backend: against a local HTTP server standing in for a remote chat API, an answer is asked once
and read back after, two clients on two servers share a directory, a timeout is kept as one,
and `cached_only` scores only the prompts whose answers are on disk, naming the others."""

from __future__ import annotations

import json
import time
from contextlib import ExitStack

import httpx
import pytest

from evaluation.language import quick_prompts, run_language
from evaluation.llm_answers import AnswerCache
from tests.chat_stub import ChatServer, JsonHandler, running

ANSWER = {"steps": [{"quote": ["bows"], "do": "bow", "amounts": [], "style": None}]}


class ChatAPI(ChatServer):
    def __init__(self, delay_s: float = 0.0) -> None:
        super().__init__(_Handler)
        self.delay_s = delay_s
        self.chats: list[dict] = []


class _Handler(JsonHandler):
    server: ChatAPI

    def do_GET(self) -> None:
        self._send(404, {"error": "not found"})

    def do_POST(self) -> None:
        body = self.read_json()
        if self.path != "/v1/chat/completions":
            return self._send(404, {"error": "not found"})
        self.server.chats.append(body)
        time.sleep(self.server.delay_s)
        self._send(200, {"choices": [{"index": 0, "message": {"role": "assistant", "content": json.dumps(ANSWER)}}]})


@pytest.fixture()
def api():
    with ExitStack() as stack:
        def start(delay_s: float = 0.0) -> ChatAPI:
            return stack.enter_context(running(ChatAPI(delay_s)))

        yield start


def _ask(client: httpx.Client, url: str, text: str) -> httpx.Response:
    return client.post(url + "/chat/completions", json={"model": "m", "messages": [{"role": "user", "content": text}]})


def test_an_answer_is_asked_once_and_shared_across_servers(api, tmp_path):
    first, second = api(), api()
    one = AnswerCache(tmp_path)
    with httpx.Client(transport=one) as client:
        a = _ask(client, first.url, "walks")
        b = _ask(client, first.url, "walks")
        c = _ask(client, first.url, "bows")
    assert a.json() == b.json() and a.status_code == b.status_code == 200 and c.status_code == 200
    assert len(first.chats) == 2 and (one.fetched, one.reused) == (2, 1)
    two = AnswerCache(tmp_path)  # another process, another server: the host is not in the key
    with httpx.Client(transport=two) as client:
        assert _ask(client, second.url, "bows").json() == c.json()
    assert second.chats == [] and (two.fetched, two.reused) == (0, 1)
    offline = AnswerCache(tmp_path, offline=True)
    with httpx.Client(transport=offline) as client:
        assert _ask(client, first.url, "walks").status_code == 200
        with pytest.raises(httpx.ConnectError, match="not in the cache"):
            _ask(client, first.url, "runs")
    assert offline.missed == 1 and len(first.chats) == 2


def test_a_timeout_is_kept_as_a_timeout(api, tmp_path):
    slow = api(delay_s=1.0)
    cache = AnswerCache(tmp_path)
    with httpx.Client(transport=cache, timeout=0.2) as client:
        with pytest.raises(httpx.TimeoutException):
            _ask(client, slow.url, "walks")
        with pytest.raises(httpx.TimeoutException, match="cached"):  # the same outcome, not a second call
            _ask(client, slow.url, "walks")
    assert len(slow.chats) == 1 and cache.timeouts == 1 and cache.reused == 1


def test_the_benchmark_resumes_from_the_cache_and_names_what_was_not_run(api, tmp_path, monkeypatch, motion_db):
    server = api()
    monkeypatch.setenv("STORYMOTION_LLM_URL", server.url)
    monkeypatch.setenv("STORYMOTION_LLM_DIALECT", "openai")
    quick = quick_prompts()
    live = run_language(backend="llm", quick=True, llm_cache=tmp_path)
    asked = len(server.chats)
    assert asked > 0 and live["llm_cache"]["answers_fetched"] == asked and "llm" in live["plan_backends"]
    again = run_language(backend="llm", quick=True, llm_cache=tmp_path, cached_only=True)
    assert len(server.chats) == asked  # nothing asked again
    assert again["not_run"] == [] and again["prompts"] == len(quick)
    assert (again["right"], again["fallbacks"]) == (live["right"], live["fallbacks"])
    for kept in list(tmp_path.glob("*.json"))[: asked // 2]:
        kept.unlink()
    partial = run_language(backend="llm", quick=True, llm_cache=tmp_path, cached_only=True)
    assert len(server.chats) == asked and partial["of_prompts"] == len(quick)
    assert 0 < len(partial["not_run"]) and partial["prompts"] == len(quick) - len(partial["not_run"])
    assert set(partial["not_run"]) <= {p.id for p in quick}


def test_a_fallback_to_the_rules_is_not_the_llms_right_answer():
    from evaluation.language import Prompt, score
    from evaluation.language_checks import Refusal

    class Planner:  # the rules refused the prompt after the LLM failed, as the benchmark expects
        def plan(self, text: str, scene: str | None, backend: str) -> Refusal:
            return Refusal("validation_error", "story", "The distance exceeds the limit.",
                           fallback="timed out after 20 s" if backend == "llm" else None)

    prompts = [Prompt("bad-x", "bad_input", "validation", "walks 1e9 m", None, {"error": True})]
    llm = score(prompts, Planner(), "llm")  # type: ignore[arg-type]
    assert (llm["right"], llm["fallbacks"], llm["right_with_fallbacks"]) == (0, 1, 1)
    assert llm["failures"][0]["why"] == ["the rules' refusal, not the llm's (the checks pass)"]
    assert "timed out after 20 s" in next(iter(llm["fallback_reasons"]))
    rules = score(prompts, Planner(), "rules")  # type: ignore[arg-type]
    assert (rules["right"], rules["fallbacks"]) == (1, 0)
