"""LLM backend against a real local HTTP server speaking the OpenAI chat-completions API."""

from __future__ import annotations

import json
import time

import pytest

from services.scheduler.domain import Scheduler
from services.scheduler.settings import SchedulerSettings
from tests.chat_stub import ChatServer, JsonHandler, running


def _move(quote: str, do: str, way: str, place: str | None, amounts: tuple = (), style: str | None = None,
          during: str | None = None) -> dict:
    return {"quote": quote.split(), "do": do, "way": way, "place": place,
            "amounts": [{"n": n, "unit": u} for n, u in amounts], "pace": "normal", "style": style, "while": during}


VALID = {"steps": [
    _move("runs happily to the bench", "run", "none", "bench", style="happy"),
    {"quote": ["waves"], "do": "wave-left-hand", "amounts": [{"n": "4", "unit": "seconds"}], "style": None},
    {"quote": ["waves"], "do": "stand", "amounts": [{"n": "3", "unit": "s"}]},
    _move("to the bench", "walk", "none", "The Old Bench", style="elderly"),
    _move("runs", "dash", "none", "gate", (("6", "seconds"),), style="normal"),
]}
QUOTED = {"steps": [  # with the story's words and an upper-body layer
    _move("walks to the  Bench", "walk", "none", "bench", during="wave-right-hand"),
    {"quote": ["bows."], "do": "bow", "amounts": [], "style": None},
    {"quote": ["kicks", "a", "ball", "hard"], "do": "kick", "amounts": [], "style": None},  # not the story's words
]}
QUOTED_STORY = "She walks to the bench while waving, then she bows. Then she kicks the ball."
INVALID = {"steps": [_move("runs", "walk", "none", "castle")]}


class FakeLLM(ChatServer):
    def __init__(self) -> None:
        super().__init__(_Handler)
        self.mode = "valid"
        self.requests: list[dict] = []
        self.headers_seen: list[dict] = []


class _Handler(JsonHandler):
    server: FakeLLM

    def do_POST(self) -> None:
        body = self.read_json()
        srv = self.server
        srv.requests.append(body)
        srv.headers_seen.append(dict(self.headers))
        if self.path != "/v1/chat/completions":
            return self._send(404, {"error": "not found"})
        mode = srv.mode
        if mode == "slow":
            time.sleep(1.5)
            content = json.dumps(VALID)
        elif mode == "http500":  # an error body that echoes part of the key
            return self._send(500, {"error": {"message": "boom: bad key sk-live-SECRET"}})
        elif mode == "garbage":
            content = "Sure! Here is your plan: walk to the bench :)"
        elif mode == "invalid-then-valid":
            content = json.dumps(INVALID if len(srv.requests) == 1 else VALID)
        elif mode == "quoted":
            content = json.dumps(QUOTED)
        elif mode == "absurd":
            content = json.dumps({"steps": [{"quote": ["bows"], "do": "bow", "style": None,
                                             "amounts": [{"n": "bench", "unit": "times"}]}]})  # not a number
        elif mode == "over":
            content = json.dumps({"steps": [{"quote": ["bows", "99", "times"], "do": "bow", "style": None,
                                             "amounts": [{"n": "99", "unit": "times"}]}]})
        else:
            content = json.dumps(VALID)
        self._send(200, {"id": "x", "object": "chat.completion", "model": body.get("model"),
                         "choices": [{"index": 0, "finish_reason": "stop",
                                      "message": {"role": "assistant", "content": content}}]})


@pytest.fixture(scope="module")
def llm_server():
    with running(FakeLLM()) as server:
        yield server


@pytest.fixture()
def llm(llm_server):
    llm_server.mode = "valid"
    llm_server.requests.clear()
    llm_server.headers_seen.clear()
    return llm_server


def _scheduler(llm: FakeLLM, timeout: float = 5.0) -> Scheduler:
    return Scheduler(SchedulerSettings(llm_url=llm.url, llm_model="test-model",
                                       llm_api_key="sk-test", llm_timeout_s=timeout))


STORY = "He runs happily to the bench and waves."


def test_valid_answer_is_used(llm, park):
    llm.mode = "valid"
    plan = _scheduler(llm).plan(STORY, park, backend="llm", vocabulary=["a person waves", "bow"])
    assert plan.backend == "llm"
    # step 4 quotes only "to the bench": a place, no motion word
    assert "LLM: step 4 of its answer quotes no motion word; left out." in plan.warnings
    got = [(s.kind, s.action, s.location, s.style) for s in plan.segments]
    assert got[0] == ("locomotion", "run", "bench", "happy")
    assert got[1] == ("action", "wave-left-hand", "bench", None)
    assert got[2][:2] == ("action", "stand")  # wait -> standing still, as the rules read "waits"
    assert got[3:] == [("locomotion", "dash", "gate", None)]
    assert plan.segments[1].end_s - plan.segments[1].start_s == pytest.approx(4.0)
    assert plan.segments[-1].end_s - plan.segments[-1].start_s == pytest.approx(6.0)
    (req,) = llm.requests
    assert req["model"] == "test-model"
    schema = req["response_format"]["json_schema"]["schema"]
    items = schema["properties"]["steps"]["items"]["anyOf"]
    forms = {f["properties"]["do"]["enum"][0]: f["properties"] for f in items}
    # the story's verbs give the motions to choose from: "runs" a gait, "waves" the waves and farewells (and
    # the database's caption near it); a turn or a stand only where the story has such a verb
    assert set(forms) == {"run", "bye", "other"}
    assert forms["run"]["do"]["enum"] == ["run"]
    assert set(forms["bye"]["do"]["enum"]) == {"bye", "byebye", "wave-both-hands", "wave-left-hand",
                                                "wave-right-hand", "a person waves"}
    assert "way" not in forms["bye"] and forms["run"]["way"]["enum"] == ["none"]  # no way word in the story
    assert "bench" in forms["run"]["place"]["anyOf"][0]["enum"]
    # a quote is made of the story's words (not its articles and subject, nor for a run the verb of a wave); it
    # states no number: no amounts
    assert forms["run"]["quote"]["items"]["enum"] == ["runs", "happily", "to", "bench", "and"]
    assert "amounts" not in forms["run"]
    prompt = req["messages"][-1]["content"]
    # only the places and captions near the story's words: the bench, not the oak tree; the waving
    assert "a person waves" in prompt and "bench" in prompt and STORY in prompt
    assert "oak tree" not in prompt and "oak tree" not in json.dumps(forms["run"]["place"])
    assert schema["properties"]["steps"]["maxItems"] == 2 + len(STORY.split()) // 2
    assert req["max_tokens"] < 1024  # the answer's room follows the story's length
    assert llm.headers_seen[0]["Authorization"] == "Bearer sk-test"


def test_invalid_then_valid_retries_once(llm, park):
    llm.mode = "invalid-then-valid"
    plan = _scheduler(llm).plan(STORY, park, backend="llm")
    assert plan.backend == "llm"
    assert len(llm.requests) == 2
    retry = llm.requests[1]["messages"]
    assert retry[-1]["role"] == "user" and "castle" in retry[-1]["content"]


def test_the_stories_numbers_are_offered_and_read_with_their_units(llm):
    from proto.v1.open_floor import open_floor_scene

    llm.mode = "absurd"  # any answer: the request is what this test reads
    _scheduler(llm).plan("He walks 150 cm forward twice, then waits a few seconds.", open_floor_scene(),
                         backend="llm")
    forms = llm.requests[0]["response_format"]["json_schema"]["schema"]["properties"]["steps"]["items"]["anyOf"]
    amount = forms[0]["properties"]["amounts"]["items"]["properties"]
    assert amount["n"]["enum"] == ["150", "twice", "few"]
    assert amount["unit"]["anyOf"][0]["enum"] == ["cm", "seconds"]


@pytest.mark.parametrize("mode", ["garbage", "http500", "absurd"])
def test_bad_answers_fall_back_to_rules(llm, park, mode):
    llm.mode = mode
    plan = _scheduler(llm).plan(STORY, park, backend="llm")
    assert plan.backend == "rules"
    assert any("LLM backend unavailable" in w for w in plan.warnings)
    # the other system's text (its error body, its answer quoted by a validation error) stays out
    assert not any("SECRET" in w or "boom" in w or "Sure!" in w or "input_value" in w for w in plan.warnings)
    assert [(s.action, s.location) for s in plan.segments] == [("run", "bench"),
                                                               ("wave-right-hand", "bench")]
    assert len(llm.requests) == (1 if mode == "http500" else 2)


def test_the_storys_own_number_over_a_limit_is_refused_as_the_rules_refuse_it(llm, park):
    from services.scheduler.domain.errors import InvalidRequest

    llm.mode = "over"
    with pytest.raises(InvalidRequest, match="repetitions '99 times' exceeds the limit of 50"):
        _scheduler(llm).plan("He bows 99 times.", park, backend="llm")
    with pytest.raises(InvalidRequest, match="repetitions"):
        _scheduler(llm).plan("He bows 99 times.", park, backend="rules")


def test_slow_answer_times_out_and_falls_back(llm, park):
    llm.mode = "slow"
    t = time.perf_counter()
    plan = _scheduler(llm, timeout=0.3).plan(STORY, park, backend="llm")
    assert time.perf_counter() - t < 1.4
    assert plan.backend == "rules"
    assert any("timed out" in w for w in plan.warnings)


def test_no_url_falls_back(park):
    plan = Scheduler(SchedulerSettings(llm_url=None)).plan(STORY, park, backend="llm")
    assert plan.backend == "rules" and "STORYMOTION_LLM_URL" in plan.warnings[0]


def test_unreachable_server_falls_back(park):
    settings = SchedulerSettings(llm_url="http://127.0.0.1:9/v1", llm_timeout_s=1.0)
    plan = Scheduler(settings).plan(STORY, park, backend="llm")
    assert plan.backend == "rules" and "request failed" in plan.warnings[0]


def test_settings_from_environment(monkeypatch):
    monkeypatch.setenv("STORYMOTION_LLM_URL", "http://example.invalid/v1")
    monkeypatch.setenv("STORYMOTION_LLM_MODEL", "m")
    monkeypatch.setenv("STORYMOTION_LLM_API_KEY", "k")
    monkeypatch.setenv("STORYMOTION_LLM_TIMEOUT_S", "2.5")
    s = SchedulerSettings()
    assert (s.llm_url, s.llm_model, s.llm_api_key.get_secret_value(), s.llm_timeout_s) == (
        "http://example.invalid/v1", "m", "k", 2.5)


def test_the_open_floor_asks_for_null_locations_not_an_empty_enum(llm):
    from jsonschema import Draft202012Validator

    from proto.v1.open_floor import open_floor_scene

    llm.mode = "absurd"  # any answer: the request is what this test reads
    _scheduler(llm).plan("He bows.", open_floor_scene(), backend="llm")
    req = llm.requests[0]
    schema = req["response_format"]["json_schema"]["schema"]
    Draft202012Validator.check_schema(schema)
    forms = schema["properties"]["steps"]["items"]["anyOf"]
    assert forms and all("place" not in form["properties"] for form in forms)
    assert "none (an open floor)" in req["messages"][-1]["content"]


def test_the_llms_quotes_become_story_spans_and_its_layer_an_upper_body_layer(llm, park):
    llm.mode = "quoted"
    plan = _scheduler(llm).plan(QUOTED_STORY, park, backend="llm")
    assert plan.backend == "llm", plan.warnings
    walk, bow, kick = plan.segments
    assert QUOTED_STORY[slice(*walk.story_span)] == "walks to the bench" and walk.location == "bench"
    assert walk.layer is not None and walk.layer.action == "wave-right-hand"
    assert walk.layer.story_span == walk.story_span
    assert QUOTED_STORY[slice(*bow.story_span)] == "bows" and bow.layer is None
    assert kick.action == "kick" and QUOTED_STORY[slice(*kick.story_span)] == "kicks"  # where its first word is
    schema = llm.requests[0]["response_format"]["json_schema"]["schema"]
    items = schema["properties"]["steps"]["items"]["anyOf"]
    forms = {f["properties"]["do"]["enum"][0]: f["properties"] for f in items}
    assert "wave-right-hand" in forms["walk"]["while"]["anyOf"][0]["enum"]
    assert "while" not in forms["bow"]  # a gesture over a gesture is not layered


def test_quote_spans_follow_the_story_in_order():
    from services.scheduler.domain.llm import quote_spans

    story = "He waves. He walks. He waves again."
    assert quote_spans(story, ["waves", "walks", "WAVES  again.", None, "jumps", "  "]) == [
        (3, 8), (13, 18), (23, 34), None, None, None]
    assert quote_spans(story, ["waves again", "He walks"]) == [(23, 34), (10, 18)]  # none after it: the first
