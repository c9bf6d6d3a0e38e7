"""Sentences that name scene places, read from the one parse: the place names parsed as one noun,
the small model's misreadings of the commonest shapes repaired, each verb with its own words."""

from __future__ import annotations

import pytest

from proto.v1.plan import Scene
from services.scheduler.domain import SchedulerError
from services.scheduler.domain.language_model import shared_language
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.parsed_text import PLACE_NOUN, prepare_many
from tests.scheduler.conftest import load_scene_dict


def _played(scheduler, story: str, scene: str = "plaza") -> list[str]:
    plan = scheduler.plan(story, load_scene_dict(scene))
    return [f"{s.action}@{s.location}" + (f"/{s.style}" if s.style else "") for s in plan.segments]


def test_place_names_are_parsed_as_one_noun_and_map_back_to_the_story():
    index = LocationIndex(Scene.model_validate(load_scene_dict("plaza")))
    story = "Max runs to the bike rack and punches twice."
    (parsed,) = prepare_many([story], shared_language().parse_many, index.char_spans)
    assert parsed.parse_text == f"He runs to the {PLACE_NOUN} and he punches twice."
    rack = next(t for t in parsed.doc if t.text == PLACE_NOUN)
    assert story[slice(*parsed.span(rack.idx, rack.idx + len(rack)))] == "bike rack"
    assert [t.pos_ for t in parsed.doc if t.lower_ in ("runs", "punches")] == ["VERB", "VERB"]


def test_a_verb_joined_after_a_place_is_a_verb(scheduler):
    # the small model reads 'waves' as a noun conjoined to the place, 'bows' as a subject
    assert _played(scheduler, "Tom walks to the cafe and waves both hands for eight seconds.") == [
        "walk@cafe", "wave-both-hands@cafe"]
    assert _played(scheduler, "Ivan walks to the bus stop and waves his right hand. He walks to the library, "
                              "bows, walks to the cafe and kicks.") == [
        "walk@bus stop", "wave-right-hand@bus stop", "walk@library", "bow@library", "walk@cafe", "kick@cafe"]


def test_each_verb_of_a_place_sentence_has_the_style_of_its_own_words(scheduler):
    assert _played(scheduler, "Kim walks happily to the stage and raises both hands.") == [
        "walk@stage/happy", "raise-up-both-hands@stage"]
    assert _played(scheduler, "Feeling tired, he walks to the library and calls out.") == [
        "walk@library/tired", "call@library"]


def test_legs_of_one_walk_keep_their_own_words(scheduler):
    story = "He walks to the clock tower, then to the cafe, then to the stage."
    plan = scheduler.plan(story, load_scene_dict("plaza"))
    assert [story[slice(*s.story_span)] for s in plan.segments if s.story_span] == [
        "He walks to the clock tower", "to the cafe", "to the stage"]


def test_a_verb_before_another_keeps_its_own_words(scheduler):
    # 'After' hangs on 'jogs': the jog's words are "she jogs to the cafe", not the dance's too
    story = "After dancing for 6 seconds, she jogs to the cafe."
    plan = scheduler.plan(story, load_scene_dict("plaza"))
    assert [(s.action, s.location, story[slice(*s.story_span)]) for s in plan.segments] == [
        ("dance-short", None, "dancing for 6 seconds"), ("run", "cafe", "she jogs to the cafe")]


def test_durations_said_without_a_number_are_stated_times(scheduler):
    plan = scheduler.plan("She walks nervously to the library and responds briefly. Then she dances for a while.",
                          load_scene_dict("plaza"))
    assert [(s.action, round(s.end_s - s.start_s, 2), s.duration_source) for s in plan.segments][1:] == [
        ("respond", 1.5, "story"), ("dance-short", 8.0, "story")]


def test_a_word_opening_a_sentence_is_a_name_only_before_a_verb_form(scheduler):
    # "While walking" is no name: the while-clause still layers the wave over the walk
    for story in ("While walking to the bench, she waves both hands.", "While walking forward, she waves both hands."):
        plan = scheduler.plan(story, load_scene_dict("park"))
        assert [(s.action, s.layer and s.layer.action) for s in plan.segments] == [("walk", "wave-both-hands")], story
    assert _played(scheduler, "Ola walks to the bench and bows.", "park") == ["walk@bench", "bow@bench"]


def test_a_before_clause_said_first_is_performed_after(scheduler):
    assert _played(scheduler, "Before bowing, he walks to the bench.", "park") == ["walk@bench", "bow@bench"]
    assert _played(scheduler, "Before he walks to the bench, he bows.", "park") == ["bow@None", "walk@bench"]
    assert _played(scheduler, "He bows before he walks to the bench.", "park") == ["bow@None", "walk@bench"]
    assert _played(scheduler, "Before walking forward, he bows.", "park") == ["bow@None", "walk@None"]


def test_walks_and_gestures_at_places_are_grounded_from_the_parse(scheduler):
    # each place noun's preposition in the dependency tree decides
    story = ("Finally she walks slowly back to the clock tower, then to the cafe. She kicks twice at the stage. "
             "He dances for ten seconds there. He runs into the library and calls out to a friend.")
    assert _played(scheduler, story) == [  # the walk to the stage is the scheduler's, to reach the kicks
        "walk@clock tower", "walk@cafe", "walk@stage", "kick@stage", "kick@stage", "dance-short@stage",
        "run@library", "call@library"]


def test_a_negated_verb_is_not_played_and_is_named(scheduler):
    plan = scheduler.plan("He does not walk to the bench, he runs to the gate. He walks to the pond without "
                          "stopping and does not wave.", load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == ["run@gate", "walk@pond"]
    assert any("'He does not walk to the bench' left out" in w for w in plan.warnings)
    assert any("'does not wave' left out" in w for w in plan.warnings)


def test_a_walk_backwards_to_a_place_keeps_its_legs(scheduler):
    assert _played(scheduler, "She walks slowly backwards to the statue, then to the pond.", "park") == [
        "walk-back@statue", "walk@pond"]


def test_a_misspelt_place_is_grounded_from_the_parse_with_one_warning(scheduler):
    plan = scheduler.plan("She walks to the benhc slowly and kicks the benhc. Then she runs to the fountian.",
                          load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == ["walk@bench", "kick@bench", "run@fountain"]
    assert plan.segments[0].speed_mps < plan.segments[2].speed_mps  # "slowly" is the walk's
    assert [w for w in plan.warnings if "taken to mean" in w] == [
        "'benhc' taken to mean location 'bench'.", "'fountian' taken to mean location 'fountain'."]


def test_a_walk_there_and_back_is_read_from_the_parse(scheduler):
    story = "He walks to the pond and back to the bench. He runs to the gate, then back."
    plan = scheduler.plan(story, load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == ["walk@pond", "walk@bench", "run@gate", "run@bench"]
    assert plan.segments[3].path[-1] == pytest.approx(plan.segments[1].path[-1], abs=0.5)  # back where it came from


def test_a_place_sentence_with_nothing_to_play_is_a_422_naming_it(scheduler):
    with pytest.raises(SchedulerError) as err:
        scheduler.plan("He never waves at the fountain.", load_scene_dict("park"))
    assert err.value.status == 422 and "'He never waves at the fountain' left out" in err.value.message


def test_a_gesture_place_said_first_or_in_front_of_is_where_it_happens(scheduler):
    # the planner walks there first: the gestures are at the places said
    assert _played(scheduler, "At the fountain, he dances for 8 seconds. He bows for two seconds in front of "
                              "the statue.", "park") == ["walk@fountain", "dance-short@fountain", "walk@statue",
                                                         "bow@statue"]


def test_walks_there_around_a_place_and_waits_at_one_read_from_the_parse(scheduler):
    plan = scheduler.plan("She looks at the statue. She walks there. He walks around the fountain for ten seconds. "
                          "She waits at the bench for 4 seconds.", load_scene_dict("park"))
    assert [f"{s.kind}:{s.action}@{s.location}" for s in plan.segments] == [
        "locomotion:walk@statue", "locomotion:walk@fountain", "locomotion:walk@fountain", "locomotion:walk@bench",
        "action:stand@bench"]
    assert plan.segments[2].end_s - plan.segments[2].start_s == pytest.approx(10.0)
    assert plan.segments[4].end_s - plan.segments[4].start_s == pytest.approx(4.0)


def test_turns_negations_legs_and_misspellings_next_to_places_read_from_the_parse(scheduler):
    story = ("He walks to the fountian and turns left. He does not wave at the fountain. She walks backwards to the "
             "pond, then to the oak tree. He runs to the flower bed and back to the bench. At the gate, he dances "
             "for 5 seconds. She walks there. He walks around the statue. He waits at the kiosk for 3 seconds.")
    # "She walks there": at the gate already, no segment
    assert _played(scheduler, story, "park") == [
        "walk@fountain", "walk-turn-left@fountain", "walk-back@pond", "walk@oak tree", "run@flower bed",
        "run@bench", "walk@gate",
        "dance-short@gate", "walk@statue", "walk@statue", "walk@kiosk", "stand@kiosk"]


def test_farewells_raises_and_nouns_that_look_like_verbs_read_from_the_parse(scheduler):
    story = ("She says goodbye to the statue. At the pond she throws both arms up. After the dance he is tired, so "
             "he walks slowly to the oak tree. Then he approaches the fountain.")
    assert _played(scheduler, story, "park") == ["bye@None", "walk@pond", "raise-up-both-hands@pond",
                                             "walk@oak tree/tired", "walk@fountain"]


def test_walks_home_to_it_and_backwards_there_read_from_the_parse(scheduler):
    # "kicks the oak tree": a kick where he is; "it" is the tree, the place named last
    plan = scheduler.plan("He walks to the pond. He kicks the oak tree. He runs back to it. He walks slowly backwards "
                          "to the gate for 5 seconds. He walks home.", load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == [
        "walk@pond", "kick@pond", "run@oak tree", "walk-back@gate", "walk@None"]
    assert plan.segments[-1].path[-1] == pytest.approx(plan.start_position, abs=0.5)


def test_a_walk_to_an_unknown_place_is_a_422_naming_it_from_the_parse(scheduler):
    with pytest.raises(SchedulerError) as err:
        scheduler.plan("He walks to the bench. Then he runs to the library.", load_scene_dict("park"))
    assert err.value.status == 422 and "Unknown location 'library'" in err.value.message
    assert "Known locations: fountain, bench" in err.value.message


def test_vague_moves_two_verbs_ways_and_sitting_read_from_the_parse(scheduler):
    # "comes into the park from the gate": nowhere to go; the last walk is the scheduler's, to reach the sitting
    story = ("She walks backwards there. He comes into the park from the gate. She makes her way to the bench. "
             "She stands there for 7 seconds, then goes back to the pond. Run to the oak tree, bow. "
             "He sits for ten seconds at the bench.")
    plan = scheduler.plan(story, load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == [
        "walk-back@None", "walk@bench", "stand@bench", "walk@pond", "run@oak tree", "bow@oak tree", "walk@bench",
        "walk@bench"]
    assert plan.segments[0].story_span == [0, 25] and plan.segments[5].story_span == [178, 181]  # "bow"
    assert plan.segments[2].end_s - plan.segments[2].start_s == pytest.approx(7.0)
    assert plan.segments[-1].end_s - plan.segments[-1].start_s == pytest.approx(10.0)  # the sitting, walked


def test_legs_after_a_gesture_misspelt_first_legs_and_unknown_legs_read_from_the_parse(scheduler):
    plan = scheduler.plan("He waves at the bench, then to the gate. He walks to the oak tre, then to the pond.",
                          load_scene_dict("park"))
    assert [f"{s.action}@{s.location}" for s in plan.segments] == [
        "walk@bench", "wave-right-hand@bench", "walk@gate", "walk@oak tree", "walk@pond"]
    assert [s.source for s in plan.segments[2:]] == ["to the gate", "He walks to the oak tre", "to the pond"]
    with pytest.raises(SchedulerError) as err:
        scheduler.plan("He walks to the gaet, then to the pond.", load_scene_dict("park"))
    assert err.value.status == 422 and "Unknown location 'gaet'. Did you mean 'gate'?" in err.value.message

