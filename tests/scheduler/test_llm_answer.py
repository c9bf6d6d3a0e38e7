"""The LLM's answer schema from the story's words and its reading into Steps (llm_answer.py), and
the worked examples of the prompt (llm_prompt.py), without a server."""

from __future__ import annotations

import json

import pytest
from jsonschema import Draft202012Validator

from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Scene
from services.scheduler.domain.errors import InvalidRequest
from services.scheduler.domain.llm_answer import AnswerReader, answer_schema
from services.scheduler.domain.llm_prompt import EXAMPLES, example_messages
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.open_vocabulary import OPEN


def _forms(schema: dict) -> dict[str, dict]:
    return {f["properties"]["do"]["enum"][0]: f["properties"] for f in schema["properties"]["steps"]["items"]["anyOf"]}


def _reader(story: str) -> AnswerReader:
    return AnswerReader(story, Scene.model_validate(open_floor_scene()), MotionLimits(600.0), [])


def test_the_examples_follow_their_own_stories_schemas_and_quote_only_their_words():
    shown = example_messages()
    assert len(shown) == 2 * len(EXAMPLES)
    for (places, story, steps), answer in zip(EXAMPLES, shown[1::2], strict=True):
        schema = answer_schema(story, places, [], len(steps))
        Draft202012Validator.check_schema(schema)
        Draft202012Validator(schema).validate(json.loads(answer["content"]))


def test_a_story_whose_verbs_name_no_motion_offers_only_other():
    forms = _forms(answer_schema("a person jumps 4 times", [], [], 4))
    assert set(forms) == {"other"}
    forms = _forms(answer_schema("she jogs backwards slowly and turns left twice", [], [], 6))
    assert forms["run"]["do"]["enum"] == ["run"] and forms["run"]["way"]["enum"] == ["backwards", "left", "none"]
    assert forms["run"]["pace"]["enum"] == ["slowly", "normal"]
    assert forms["turn"]["way"]["enum"] == ["left", "none"] and forms["turn"]["amounts"]["items"]["properties"][
        "n"]["enum"] == ["twice"]


def test_the_reader_reads_the_storys_words_and_names_each_repair():
    story = "a person walks 2 meters backwards and then bows three times"
    answer = {"steps": [
        {"quote": ["walks", "2"], "do": "walk", "way": "backwards", "amounts": [], "while": None},
        {"quote": ["meters"], "do": "walk", "way": "backwards", "amounts": []},  # no motion word
        {"quote": ["bows"], "do": "bow", "amounts": [{"n": "three", "unit": "times"}]},
        {"quote": ["bows"], "do": "bow", "amounts": []},  # the same words and motion again
        {"quote": ["jumps"], "do": "other"},
    ]}
    reading = _reader(story).read(answer)
    walk, *bows, other = reading.steps
    assert (walk.kind, walk.action, walk.direction_deg, walk.distance_m) == ("relative", "walk", 180.0, 2.0)
    assert [b.action for b in bows] == ["bow"] * 3
    assert other.action == OPEN and other.text == "jumps"
    assert reading.warnings == [
        "LLM: step 2 of its answer quotes no motion word; left out.",
        "LLM: step 4 of its answer repeats step 3's words and motion; left out.",
        "LLM: step 1 of its answer gives no amounts; its clause states '2 meters'.",
    ]
    assert story[slice(*walk.span)] == "walks 2"


def test_a_number_over_a_limit_is_refused_naming_it():
    step = {"quote": ["walks"], "do": "walk", "way": "forward", "amounts": [{"n": "1e9", "unit": "metres"}]}
    with pytest.raises(InvalidRequest, match="distance '1e9 metres' exceeds the limit of 1000 m"):
        _reader("a person walks 1e9 metres forward").read({"steps": [step]})
