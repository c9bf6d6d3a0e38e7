"""The LLM backend speaks the structured-output dialects of real servers, found by a probe or
set, and tells a server that refuses a dialect from one that answers badly."""

from __future__ import annotations

import json
from contextlib import ExitStack

import pytest

from services.scheduler.domain import Scheduler
from services.scheduler.domain.llm_dialects import is_refusal, request_for
from services.scheduler.settings import SchedulerSettings
from tests.chat_stub import ChatServer, JsonHandler, running

ANSWER = {"steps": [{"quote": ["walks", "to", "the", "bench"], "do": "walk", "way": "none", "place": "bench",
                     "amounts": [], "pace": "normal", "style": None, "while": None},
                    {"quote": ["dribbles"], "do": "dribble a basketball", "amounts": [{"n": "4", "unit": "seconds"}],
                     "style": None}]}
# llama-cpp-python 0.3.x's answer to OpenAI's json_schema form, as measured
LLAMA_REFUSAL = {"error": {"message": "1 validation error: {'type': 'literal_error', 'loc': ('body', "
                           "'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\"}"}}


class Server(ChatServer):
    def __init__(self, kind: str) -> None:
        super().__init__(Handler)
        self.kind = kind
        self.seen: list[tuple[str, dict]] = []
        self.answer = json.dumps(ANSWER)


class Handler(JsonHandler):
    server: Server

    def do_POST(self) -> None:
        body = self.read_json()
        srv = self.server
        srv.seen.append((self.path, body))
        if srv.kind == "ollama":
            if self.path != "/api/chat":
                return self._send(404, {"error": "404 page not found"})
            assert body["format"]["required"] == ["steps"] and body["stream"] is False
            return self._send(200, {"model": body["model"], "message": {"role": "assistant", "content": srv.answer},
                                    "done": True})
        form = body.get("response_format", {})
        if srv.kind == "llama.cpp" and form.get("type") != "json_object":
            return self._send(500, LLAMA_REFUSAL)
        if srv.kind == "llama.cpp":
            assert "steps" in form["schema"]["properties"]
        if srv.kind == "openai" and form.get("type") != "json_schema":
            return self._send(400, {"error": {"message": "Invalid parameter: response_format"}})
        self._send(200, {"choices": [{"index": 0, "message": {"role": "assistant", "content": srv.answer}}]})


@pytest.fixture()
def serve():
    with ExitStack() as stack:
        def start(kind: str) -> Server:
            return stack.enter_context(running(Server(kind)))

        yield start


VOCABULARY = ["walk", "dribble a basketball", "jump"]


@pytest.mark.parametrize("kind", ["openai", "llama.cpp", "ollama"])
def test_the_probe_finds_each_servers_dialect_and_keeps_it(serve, park, kind):
    server = serve(kind)
    scheduler = Scheduler(SchedulerSettings(llm_url=server.url, llm_model="m"))
    for _ in range(2):
        plan = scheduler.plan("She walks to the bench and dribbles.", park, backend="llm", vocabulary=VOCABULARY)
        assert plan.backend == "llm", plan.warnings
        assert [(s.action, s.text) for s in plan.segments] == [("walk", "walk"),
                                                              ("dribble-a-basketball", "dribble a basketball")]
    assert scheduler._llm_dialects == {server.url: kind}
    probes = {"openai": 0, "llama.cpp": 1, "ollama": 2}[kind]
    assert len(server.seen) == probes + 2  # the refusals once, then one request per plan


def test_a_set_dialect_is_used_and_a_refusal_is_named(serve, park):
    server = serve("llama.cpp")
    plan = Scheduler(SchedulerSettings(llm_url=server.url, llm_dialect="llama.cpp")).plan(
        "She walks to the bench and dribbles.", park, backend="llm", vocabulary=VOCABULARY)
    assert plan.backend == "llm" and len(server.seen) == 1
    plan = Scheduler(SchedulerSettings(llm_url=server.url, llm_dialect="openai")).plan(
        "She walks to the bench.", park, backend="llm")
    assert plan.backend == "rules"
    assert any("refused the openai structured-output form" in w for w in plan.warnings)


def test_a_bad_answer_is_not_a_refusal(serve, park):
    server = serve("llama.cpp")
    server.answer = "Sure! She walks to the bench."
    plan = Scheduler(SchedulerSettings(llm_url=server.url)).plan("She walks to the bench.", park, backend="llm")
    assert plan.backend == "rules"
    assert any("a bad answer, not a refused dialect" in w for w in plan.warnings)


def test_refusals_and_requests():
    assert is_refusal("openai", 500, json.dumps(LLAMA_REFUSAL))
    assert not is_refusal("openai", 500, '{"error": {"message": "boom"}}') and not is_refusal("openai", 200, "")
    assert is_refusal("ollama", 404, "404 page not found")
    url, body = request_for("ollama", "http://h:11434/v1", "m", [], {"type": "object"}, 50)
    assert url == "http://h:11434/api/chat" and body["format"] == {"type": "object"}
