"""The LLM backend on a story with several characters (services/scheduler/domain/llm_cast.py):
the rules' cast analysis gives each clause to its character, the LLM plans each clause. Against
a local HTTP server standing in for a remote chat API that answers each clause it is sent."""

from __future__ import annotations

import json
import re

import pytest

from proto.v1.cast import CastPlan
from services.scheduler.domain import Scheduler
from services.scheduler.settings import SchedulerSettings
from tests.chat_stub import ChatServer, JsonHandler, running
from tests.scheduler.conftest import load_scene_dict

STORY = "Anna walks to the bench while Ben runs to the fountain. Then Anna waves at Ben and he bows."
# what a good model answers for each piece of a clause the cast analysis sends
ANSWERS = [
    ("walks to the bench", {"do": "walk", "way": "none", "place": "bench", "pace": "normal", "while": None}),
    ("runs to the fountain", {"do": "run", "way": "none", "place": "fountain", "pace": "normal", "while": None}),
    ("waves", {"do": "wave-right-hand"}),
    ("bows", {"do": "bow"}),
]


class ChatAPI(ChatServer):
    def __init__(self) -> None:
        super().__init__(_Handler)
        self.stories: list[str] = []
        self.mode = "good"


class _Handler(JsonHandler):
    server: ChatAPI

    def do_POST(self) -> None:
        body = self.read_json()
        if self.path != "/v1/chat/completions":
            return self._send(404, {"error": "not found"})
        story = re.search(r"<story>\n(.*)\n</story>", body["messages"][-1]["content"], re.S).group(1)
        self.server.stories.append(story)
        if self.server.mode == "down":
            return self._send(503, {"error": "overloaded"})
        steps = [dict(step, quote=words.split(), amounts=[], style=None)
                 for words, step in ANSWERS if words in story]
        if self.server.mode == "bad for ben" and "runs" in story:
            steps = [dict(steps[0], place="castle")]  # no such place, every time
        content = json.dumps({"steps": steps})
        self._send(200, {"choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]})


@pytest.fixture(scope="module")
def api():
    with running(ChatAPI()) as server:
        yield server


@pytest.fixture()
def llm(api):
    api.stories.clear()
    api.mode = "good"
    return api


def _scheduler(api: ChatAPI) -> Scheduler:
    return Scheduler(SchedulerSettings(llm_url=api.url, llm_model="m", llm_dialect="openai", llm_timeout_s=5))


def _track(cast: CastPlan, name: str) -> list[str]:
    plan = next(m.plan for m in cast.characters if m.name == name)
    return [f"{s.action}@{s.location or '-'}" for s in plan.segments if s.action != "stand"]


def test_each_character_gets_its_own_clauses_planned_by_the_llm(llm):
    park = load_scene_dict("park")
    cast = _scheduler(llm).plan_story(STORY, park, backend="llm")
    assert isinstance(cast, CastPlan) and cast.backend == "llm", cast.warnings
    assert [m.name for m in cast.characters] == ["Anna", "Ben"]
    assert all(m.plan.backend == "llm" for m in cast.characters)
    # one request per clause, each the clause of one character with the others taken out, after its subject
    assert sorted(llm.stories) == ["bows", "runs to the fountain", "walks to the bench", "waves"]
    assert _track(cast, "Anna")[0] == "walk@bench" and "wave-right-hand@bench" in _track(cast, "Anna")
    assert _track(cast, "Ben")[0] == "run@fountain" and _track(cast, "Ben")[-1].startswith("bow@")
    # the tracks are tied as the rules' are: the same characters, ties and actions in order
    rules = Scheduler().plan_story(STORY, park)
    assert [m.name for m in rules.characters] == ["Anna", "Ben"]
    assert [(i.kind, i.character, i.other) for i in cast.interactions] == [
        (i.kind, i.character, i.other) for i in rules.interactions]
    for name in ("Anna", "Ben"):
        assert _track(cast, name) == _track(rules, name)
    # a segment's words are the story's, inside its own character's clause
    walk = next(m.plan for m in cast.characters if m.name == "Anna").segments[0]
    assert STORY[slice(*walk.story_span)] == "walks to the bench"
    bow = [s for s in next(m.plan for m in cast.characters if m.name == "Ben").segments if s.action == "bow"][0]
    assert STORY[slice(*bow.story_span)] == "bows"


def test_a_character_without_a_usable_answer_is_read_by_the_rules(llm):
    llm.mode = "bad for ben"
    cast = _scheduler(llm).plan_story(STORY, load_scene_dict("park"), backend="llm")
    backends = {m.name: m.plan.backend for m in cast.characters}
    assert backends == {"Anna": "llm", "Ben": "rules"} and cast.backend == "rules"
    assert any(w.startswith("Ben: LLM backend unavailable") for w in cast.warnings), cast.warnings
    assert not any(w.startswith("Anna: LLM backend") for w in cast.warnings)
    assert _track(cast, "Ben")[0] == "run@fountain"  # the rules' reading of his clauses


def test_a_server_that_fails_is_not_asked_again_for_the_other_characters(llm):
    llm.mode = "down"
    cast = _scheduler(llm).plan_story(STORY, load_scene_dict("park"), backend="llm")
    assert cast.backend == "rules" and all(m.plan.backend == "rules" for m in cast.characters)
    assert len(llm.stories) == 1  # the first clause's request; nobody asked after that
    assert sum("HTTP 503" in w for w in cast.warnings) == 2  # each character says why
    assert _track(cast, "Anna") == _track(Scheduler().plan_story(STORY, load_scene_dict("park")), "Anna")


def test_without_a_server_the_cast_is_the_rules_and_says_so():
    cast = Scheduler(SchedulerSettings(llm_url=None)).plan_story("Anna waves. Ben bows.", load_scene_dict("park"),
                                                                 backend="llm")
    assert isinstance(cast, CastPlan) and cast.backend == "rules"
    assert [w for w in cast.warnings if "STORYMOTION_LLM_URL" in w] == [
        "Anna: LLM backend unavailable (STORYMOTION_LLM_URL is not set); the embedded parser read this character.",
        "Ben: LLM backend unavailable (STORYMOTION_LLM_URL is not set); the embedded parser read this character."]
    json.loads(cast.model_dump_json())


def test_a_character_with_no_clause_of_its_own_to_read_is_no_fallback(llm):
    cast = _scheduler(llm).plan_story("Anna walks to the bench. Ben follows her.", load_scene_dict("park"),
                                      backend="llm")
    assert llm.stories == ["walks to the bench"]  # nothing of Ben's to ask about: the cast's follow is his plan
    assert cast.backend == "llm" and [m.plan.backend for m in cast.characters] == ["llm", "llm"], cast.warnings
    assert [(i.kind, i.character, i.other) for i in cast.interactions] == [("follow", "Ben", "Anna")]
