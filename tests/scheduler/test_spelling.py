"""Misspelt destinations are found once, from the parse (spelling.py): the plan goes
where the story meant, a warning names each misspelling and its reading, and a word close to
no location is still an UnknownLocation that names the nearest."""

from __future__ import annotations

import pytest

from proto.v1.plan import Scene
from services.scheduler.domain import motion_grammar as mg
from services.scheduler.domain import story_reader
from services.scheduler.domain.errors import UnknownLocation
from services.scheduler.domain.language_model import shared_language
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.parsed_text import prepare_many
from services.scheduler.domain.spelling import misspelt_destinations, parsed_misspellings
from services.scheduler.domain.story_reader import ParseResult, read_story
from tests.scheduler.conftest import load_scene_dict

STORY = ("She walks to the fontain. Then she runs to the bech and sits on the bech for 4 seconds. "
         "Finally she walks to the kiosc and waves.")


def parse_story(story: str, index: LocationIndex, max_step_s: float) -> ParseResult:
    return read_story(story, index, shared_language(), MotionLimits(max_step_s))


@pytest.fixture(scope="module")
def index() -> LocationIndex:
    return LocationIndex(Scene.model_validate(load_scene_dict("park")))


def test_several_misspelt_destinations_are_parsed_once(index, monkeypatch):
    calls = []
    spelling = story_reader.parsed_misspellings
    monkeypatch.setattr(story_reader, "parsed_misspellings", lambda *a: calls.append(a) or spelling(*a))
    result = parse_story(STORY, index, 120.0)
    assert len(calls) == 1  # the story is read for misspellings once, not again per sentence or verb
    assert result.warnings == [
        "'fontain' taken to mean location 'fountain'.",
        "'bech' taken to mean location 'bench'.",
        "'kiosc' taken to mean location 'kiosk'.",
    ]
    got = [(s.kind, s.action, s.location) for s in result.steps]
    assert got == [
        ("locomotion", "walk", "fountain"),
        ("locomotion", "run", "bench"),
        ("wander", "walk", "bench"),  # "sits on the bech": the later mention is corrected too
        ("locomotion", "walk", "kiosk"),
        ("action", "wave-right-hand", None),
    ]


def test_the_plan_carries_the_spelling_warnings(scheduler):
    plan = scheduler.plan(STORY, load_scene_dict("park"))
    assert [s.location for s in plan.segments if s.kind == "locomotion"][:2] == ["fountain", "bench"]
    assert sum("taken to mean location" in w for w in plan.warnings) == 3


def test_a_misspelling_close_to_no_location_is_unknown_naming_the_nearest(index):
    with pytest.raises(UnknownLocation) as info:
        parse_story("She walks to the fontain, then she runs to the bnh.", index, 120.0)
    err = info.value
    assert (err.name, err.nearest, err.type, err.field) == ("bnh", "bench", "unknown_location", "story")
    assert "Unknown location 'bnh'. Did you mean 'bench'?" in err.message
    assert "Known locations: fountain, bench, oak tree" in err.message


def test_a_name_written_with_a_hyphen_is_the_name(index):
    # "flower-bed" is one story token but the name "flower bed" once normalised: no error, no warning
    result = parse_story("He walks to the flower-bed and bows.", index, 120.0)
    assert [(s.kind, s.location) for s in result.steps] == [("locomotion", "flower bed"), ("action", None)]
    assert result.warnings == []


def test_misspelt_destinations_one_per_misspelling_and_none_for_exact_names(index):
    clauses = [["walks", "to", "the", "old", "bech"], ["runs", "to", "the", "bech"],
               ["walks", "to", "the", "old", "oak"], ["runs", "into", "the", "park"],
               ["walks", "to", "the", "left"], ["dashes", "towards", "the", "pnd", "slowly"]]
    fixes = misspelt_destinations(clauses, index, mg.VERB_FORMS)
    # the longest trailing n-gram that is close to a name or alias ("the old bench" is one)
    assert [(f.wrong, f.name) for f in fixes] == [(("old", "bech"), "bench"), (("bech",), "bench"),
                                                  (("pnd",), "pond")]



def test_misspellings_are_read_from_the_parse_words(index):
    # a hyphenated word is one word; a comma or "next" ends the phrase; "next to" is no to-phrase
    story = "He walks to the flowr-bed, then to the kiosc next. She waits next to the bech."
    prepared = prepare_many([story], shared_language().parse_many, index.char_spans)
    fixes = parsed_misspellings(prepared, index, mg.VERB_FORMS)
    assert [(f.wrong, f.name) for f in fixes] == [(("flowr-bed",), "flower bed"), (("kiosc",), "kiosk")]
