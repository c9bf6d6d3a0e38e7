"""The LLM's answer schema from the story's words and its reading into Steps (llm_answer.py), and
the worked examples of the prompt (llm_prompt.py), without a server."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Scene
from services.scheduler.domain.errors import InvalidRequest
from services.scheduler.domain.llm_answer import AnswerReader, answer_schema
from services.scheduler.domain.llm_prompt import EXAMPLES, example_messages, places_at
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.open_vocabulary import OPEN

REPO = Path(__file__).resolve().parents[2]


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


def test_a_gesture_or_a_stand_is_done_at_a_place_its_own_clause_puts_it_at():
    park = Scene.model_validate_json((REPO / "examples" / "scenes" / "park.json").read_text())
    story = "Anna waves, walks to the fountain and waits at the bench"
    assert places_at(story, park) == ["bench"]  # "to the fountain" is where she goes, not where she waits
    forms = _forms(answer_schema(story, ["fountain", "bench"], [], 6, places_at(story, park)))
    assert forms["walk"]["place"]["anyOf"][0]["enum"] == ["fountain", "bench"]
    assert forms["stand"]["place"]["anyOf"][0]["enum"] == ["bench"]
    wave = next(f for f in forms.values() if "wave-right-hand" in f["do"]["enum"])
    assert wave["place"]["anyOf"][0]["enum"] == ["bench"]
    assert "place" not in _forms(answer_schema(story, ["fountain", "bench"], [], 6))["stand"]  # none said: none offered
    reader = AnswerReader(story, park, MotionLimits(600.0), [])
    reading = reader.read({"steps": [
        {"quote": ["waves"], "do": "wave-right-hand", "place": "bench"},  # its clause names no place
        {"quote": ["walks"], "do": "walk", "way": "none", "place": "fountain"},
        {"quote": ["waits"], "do": "stand", "place": "bench"},
    ]})
    assert [(st.action, st.location) for st in reading.steps] == [
        ("wave-right-hand", None), ("walk", "fountain"), ("stand", "bench")]
    assert reading.warnings == ["LLM: step 1 of its answer puts it at 'bench', which its clause does not name; "
                                "done where the character is."]


def test_the_same_words_read_as_two_gestures_are_one():
    story = "she waves, then bows"
    reading = _reader(story).read({"steps": [
        {"quote": ["waves"], "do": "wave-right-hand"},
        {"quote": ["waves"], "do": "wave-left-hand"},  # the model choosing twice for the same words
        {"quote": ["bows"], "do": "bow"},
    ]})
    assert [(st.action, st.span) for st in reading.steps] == [("wave-right-hand", (4, 9)), ("bow", (16, 20))]
    assert reading.warnings == ["LLM: step 2 of its answer repeats step 1's words and motion; left out."]


def test_a_place_name_names_no_motion():
    story = "he runs to the bus stop"
    assert "stand" in _forms(answer_schema(story, ["bus stop"], [], 4))  # "stop" read as a verb
    forms = _forms(answer_schema(story, ["bus stop"], [], 4, motion_text="he runs to the  "))
    assert set(forms) == {"run", "other"}


def test_a_step_quotes_only_words_that_may_mean_its_motion():
    forms = _forms(answer_schema("walks to the statue and kicks twice", ["statue"], [], 6))
    quotes = {do: f["quote"]["items"]["enum"] for do, f in forms.items()}
    assert quotes == {"walk": ["walks", "to", "statue", "and", "twice"],  # a walk cannot quote "kicks"
                      "kick": ["to", "statue", "and", "kicks", "twice"],  # nor a kick "walks"
                      "other": ["to", "statue", "and", "twice"]}
    forms = _forms(answer_schema("she walks forward while waving", [], [], 4))
    assert "waving" in forms["walk"]["quote"]["items"]["enum"]  # the gesture done meanwhile is the walk's words
    assert set(_forms(answer_schema("she walks", [], [], 3))) == {"walk"}  # no word left for `other`


def test_a_step_quoting_only_a_place_names_no_motion():
    park = Scene.model_validate_json((REPO / "examples" / "scenes" / "park.json").read_text())
    reading = AnswerReader("walks to the fountain", park, MotionLimits(600.0), []).read({"steps": [
        {"quote": ["walks", "to"], "do": "walk", "way": "none", "place": "fountain"},
        {"quote": ["fountain", "to"], "do": "walk", "way": "none", "place": None},
    ]})
    assert [(st.action, st.location) for st in reading.steps] == [("walk", "fountain")]
    assert reading.warnings == ["LLM: step 2 of its answer quotes no motion word; left out."]
