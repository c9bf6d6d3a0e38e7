"""The motion language relative to the character: directions, distances in metres
and steps, speeds, turns, standing, counts, the honest vocabulary and the limits."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from services.scheduler.domain import Scheduler, SchedulerError
from services.scheduler.domain.quantities import number_value, quantities
from services.scheduler.domain.vocabulary import STEP_LENGTH_M

OPEN = {"name": "open", "bounds": {"min": [-20, -20], "max": [20, 20]},
        "start": {"position": [0, 0], "facing": 0}, "locations": [{"name": "post", "position": [0, 15]}]}
CAPTIONS = ["walk", "run", "wave the right hand", "kick", "jump", "bow"]


@pytest.fixture(scope="module")
def scheduler() -> Scheduler:
    return Scheduler()


def _local(plan, point):
    """A ground point in the start's frame: (left, forward) metres."""
    f = math.radians(plan.start_facing)
    d = np.asarray(point) - np.asarray(plan.start_position)
    fwd = np.array([math.sin(f), math.cos(f)])
    left = np.array([math.sin(f + math.pi / 2), math.cos(f + math.pi / 2)])
    return float(d @ left), float(d @ fwd)


@pytest.mark.parametrize("facing", [0.0, 90.0, 225.0])
def test_two_metres_forward_ends_two_metres_ahead_whatever_the_facing(scheduler, facing):
    scene = {**OPEN, "start": {"position": [1, -2], "facing": facing}}
    plan = scheduler.plan("a person walks 2.0 m forward", scene)
    (seg,) = plan.segments
    left, fwd = _local(plan, seg.path[-1])
    assert seg.action == "walk" and fwd == pytest.approx(2.0, abs=1e-3) and abs(left) < 1e-3
    assert seg.story_span == [0, 28]


def test_steps_backward_use_the_step_length_then_a_left_turn(scheduler):
    plan = scheduler.plan("a person takes three steps backward and then turns left", OPEN)
    back, turn = plan.segments
    assert back.action == "walk-back" and all(abs(f) < 1e-6 for f in back.facing)  # keeps facing
    _, fwd = _local(plan, back.path[-1])
    assert fwd == pytest.approx(-3 * STEP_LENGTH_M["walk-back"], abs=1e-3)
    assert turn.action == "walk-turn-left"
    assert (turn.facing[-1] - back.facing[-1]) % 360 == pytest.approx(90.0)  # + = left


def test_sideways_and_diagonal_follow_the_convention(scheduler):
    plan = scheduler.plan("a person walks 3 metres to the right. Then he walks diagonally forward to the left "
                          "for 2 m.", OPEN)
    right, diag = plan.segments
    assert right.action == "walk-right" and right.path[-1][0] == pytest.approx(-3.0, abs=1e-3)
    d = np.asarray(diag.path[-1]) - np.asarray(diag.path[0])
    assert d == pytest.approx([math.sqrt(2), math.sqrt(2)], abs=1e-3)  # left is +X when facing +Z


def test_a_stated_speed_times_the_move_and_picks_the_gait(scheduler):
    plan = scheduler.plan("a person walks 3 m forward at 0.5 m/s", OPEN)
    (seg,) = plan.segments
    assert seg.speed_mps == pytest.approx(0.5, rel=0.02) and seg.end_s == pytest.approx(6.0, abs=0.05)
    plan = scheduler.plan("a person moves forward at 18 km/h for 10 metres", OPEN)
    assert plan.segments[0].gait in ("run", "dash") and plan.segments[0].speed_mps == pytest.approx(5.0, rel=0.02)


def test_standing_still_does_not_travel_and_the_stand_is_a_verb(scheduler):
    scene = {**OPEN, "locations": [{"name": "ice cream stand", "position": [5, 5]}]}
    plan = scheduler.plan("a person crosses arms and stands still for 4 seconds", scene, vocabulary=CAPTIONS)
    assert [s.kind for s in plan.segments] == ["action"] and plan.segments[0].action == "stand"
    assert plan.segments[0].end_s == pytest.approx(4.0) and plan.segments[0].path == [[0.0, 0.0]]
    assert any("cross" in w and "left out" in w for w in plan.warnings)  # named, not walked
    plan = scheduler.plan("She walks to the ice cream stand.", scene)
    assert plan.segments[-1].location == "ice cream stand"


def test_counts_are_real_repetitions(scheduler):
    plan = scheduler.plan("a person waves three times", OPEN)
    assert [s.action for s in plan.segments] == ["wave-right-hand"] * 3
    plan = scheduler.plan("a person kicks with the left leg and then with the right", OPEN)
    assert [s.action for s in plan.segments] == ["kick", "kick"]
    plan = scheduler.plan("a person bows twice and then does it again", OPEN)
    assert [s.action for s in plan.segments] == ["bow"] * 3


def test_forward_turn_around_and_back_returns_to_the_start(scheduler):
    plan = scheduler.plan("a person walks forward, turns around and walks back to where it started", OPEN)
    assert [s.action for s in plan.segments] == ["walk", "walk-turn-left", "walk"]
    assert np.linalg.norm(np.asarray(plan.segments[-1].path[-1])) < 0.05


def test_a_move_that_would_leave_the_scene_is_shortened_with_a_warning(scheduler):
    plan = scheduler.plan("a person runs 50 m forward", OPEN)
    (seg,) = plan.segments
    assert seg.path[-1][1] < 20.0 and seg.path[-1][1] > 18.0
    assert any("shortened from 50.00 m" in w and "edge" in w for w in plan.warnings)
    scene = {**OPEN, "obstacles": [{"kind": "circle", "center": [0, 5], "radius": 1.0}]}
    plan = scheduler.plan("a person walks 5 m forward", scene)  # ends in the obstacle (one that ends past it is routed)
    assert plan.segments[0].path[-1][1] < 4.0 and any("obstacle 0" in w for w in plan.warnings)


def test_a_circle_clockwise_and_a_layered_while(scheduler):
    plan = scheduler.plan("someone walks in a circle clockwise", OPEN)
    (seg,) = plan.segments
    assert np.linalg.norm(np.asarray(seg.path[-1]) - seg.path[0]) < 0.05
    assert max(p[0] for p in seg.path) < 1e-6  # clockwise from +Z turns right, towards -X


@pytest.mark.parametrize("text", ["a person waves while walking forward", "a person walks forward while waving",
                                  "someone walks forward as he waves"])
def test_a_gesture_while_walking_is_one_layered_locomotion_segment(scheduler, text):
    plan = scheduler.plan(text, OPEN)
    (seg,) = plan.segments  # one segment, not the walk then the wave
    assert seg.kind == "locomotion" and seg.action == "walk"
    assert seg.layer is not None and seg.layer.action.startswith("wave")
    assert text[slice(*seg.layer.story_span)] in seg.layer.source and "wav" in seg.layer.source
    assert _local(plan, seg.path[-1])[1] > 1.0 and not plan.warnings


def test_two_gestures_at_the_same_time_are_not_layered(scheduler):
    plan = scheduler.plan("a person waves while bowing", OPEN)
    assert all(s.layer is None for s in plan.segments) and len(plan.segments) == 2


def test_nothing_playable_is_a_422_naming_each_missing_motion():
    with pytest.raises(SchedulerError) as err:
        Scheduler().plan("a person squats deeply and then rolls", OPEN, vocabulary=CAPTIONS)
    msg = str(err.value)
    assert err.value.status == 422 and err.value.field == "story"
    assert "squat" in msg and "roll" in msg and "Bring your own mocap" in msg


@pytest.mark.parametrize(("story", "words"), [
    ("a person walks 1e9 metres", "limit"), ("a person takes -3 steps", "positive"),
    ("a person stands still for 99999 hours", "limit"), ("a person jumps 1000 times", "limit"),
    ("a person turns 99999 degrees", "limit"), ("a person walks at 300 m/s", "limit"),
])
def test_bad_quantities_are_a_422_naming_the_field_and_the_limit(scheduler, story, words):
    with pytest.raises(SchedulerError) as err:
        scheduler.plan(story, OPEN, vocabulary=CAPTIONS)
    assert err.value.status == 422 and err.value.field == "story" and words in str(err.value)


def test_every_segment_names_its_characters(scheduler):
    story = "She walks to the post. Then she takes two steps to the left and waves twice."
    plan = scheduler.plan(story, OPEN)
    spans = [s.story_span for s in plan.segments]
    assert all(sp is not None and 0 <= sp[0] < sp[1] <= len(story) for sp in spans)
    assert story[spans[0][0]:spans[0][1]].lower().startswith("she walks to the post")
    assert "waves twice" in story[spans[-1][0]:spans[-1][1]]


@pytest.mark.parametrize(("text", "kind", "value"), [
    ("2 m", "distance", 2.0), ("50cm", "distance", 0.5), ("6 ft", "distance", 1.8288),
    ("three steps", "steps", 3.0), ("a few steps", "steps", 3.0), ("0.5 m/s", "speed", 0.5),
    ("18 km/h", "speed", 5.0), ("90 degrees", "angle", 90.0), ("4 times", "count", 4.0),
    ("twice", "count", 2.0), ("twenty-five seconds", "time", 25.0), ("2 min", "time", 120.0),
    ("two and a half metres", "distance", 2.5), ("half a metre", "distance", 0.5),
])
def test_quantities_in_words_and_digits(text, kind, value):
    (q,) = quantities(f"he does it {text} now")
    assert (q.kind, q.text) == (kind, text) and q.value == pytest.approx(value)


def test_number_words():
    assert number_value("one hundred and five".replace(" and ", " ")) == 105.0
    assert number_value("a couple of") == 2.0 and number_value("banana") is None


def test_standing_takes_the_database_standing_caption_or_stays_stand(scheduler):
    plan = scheduler.plan("a person stands still", OPEN, vocabulary=CAPTIONS + ["stand idle"])
    assert plan.segments[0].text == "stand idle" and plan.warnings == []
    plan = scheduler.plan("a person stands still", OPEN, vocabulary=CAPTIONS)
    # no standing caption: 'stand' as planned, no warning (retrieval holds a real standing pose)
    assert plan.segments[0].action == "stand" and plan.segments[0].text == "stand" and plan.warnings == []


def test_a_verbless_continuation_is_a_move_of_its_own(scheduler):
    # gapping: "and then 3 m to the left" goes on with the same verb, a move of its own
    plan = scheduler.plan("a person walks 3 m to the right and then 3 m to the left", OPEN)
    right, left = plan.segments
    assert (right.action, left.action) == ("walk-right", "walk-left")
    assert _local(plan, right.path[-1]) == pytest.approx((-3.0, 0.0), abs=1e-3)
    assert _local(plan, left.path[-1]) == pytest.approx((0.0, 0.0), abs=1e-3)
    plan = scheduler.plan("a person walks 4 meters forward, then 4 meters to the right", OPEN)
    assert _local(plan, plan.segments[-1].path[-1]) == pytest.approx((-4.0, 4.0), abs=1e-3)
    # one direction said in two words is one move, not two
    (diag,) = scheduler.plan("a person walks diagonally forward and to the left for 2 m", OPEN).segments
    assert _local(plan, diag.path[-1]) == pytest.approx((math.sqrt(2), math.sqrt(2)), abs=1e-3)


def test_a_turn_after_a_walk_takes_its_own_side_and_a_stated_way_back(scheduler):
    plan = scheduler.plan("a person walks straight ahead for 3 meters and turns left", OPEN)
    walk, turn = plan.segments
    assert walk.action == "walk" and _local(plan, walk.path[-1]) == pytest.approx((0.0, 3.0), abs=1e-3)
    assert turn.facing[-1] == pytest.approx(90.0)
    plan = scheduler.plan("a person jogs 5 meters forward and then walks 5 meters back", OPEN)
    assert _local(plan, plan.segments[-1].path[-1]) == pytest.approx((0.0, 0.0), abs=1e-3)


def test_a_while_clause_first_is_layered_too(scheduler):
    (seg,) = scheduler.plan("while running, a person raises both hands", OPEN).segments
    assert seg.kind == "locomotion" and seg.action == "run" and seg.layer is not None
    assert seg.layer.action == "raise-up-both-hands"


class _Table:
    """A caption matcher with fixed similarities (a stand-in for the sentence encoder)."""

    def __init__(self, sims):
        self.sims = sims

    def nearest_many(self, texts, captions, k):
        return [sorted(((c, self.sims.get((t, c), 0.0)) for c in captions), key=lambda cs: -cs[1])[:k]
                for t in texts]


def test_a_caption_near_only_through_objects_is_no_match():
    # "trip over" ~ "call someone over" by the particle; "trip" alone is far from it: named, not played
    captions = ["call someone over", "toss balls in the air"]
    sims = {("trip over", "call someone over"): 0.55, ("trip", "call someone over"): 0.2,
            ("juggle", "toss balls in the air"): 0.6}
    plan = Scheduler(caption_matcher=_Table(sims)).plan("a person walks forward and trips over", OPEN,
                                                        vocabulary=captions)
    assert [s.action for s in plan.segments] == ["walk"]
    assert any("'trip over'" in w and "'trip' itself is only 0.20" in w for w in plan.warnings)
    plan = Scheduler(caption_matcher=_Table(sims)).plan("a person juggles", OPEN, vocabulary=captions)
    assert [s.text for s in plan.segments] == ["toss balls in the air"]  # another verb, the same action


PARK = json.loads((Path(__file__).resolve().parents[2] / "examples" / "scenes" / "park.json").read_text())


def test_a_sentence_naming_a_place_still_turns_and_layers(scheduler):
    # the place grounded by the rules, the turn and the "while" read by the grammar
    plan = scheduler.plan("A woman walks to the pond, turns around and waves with both hands.", PARK)
    walk, turn, wave = plan.segments
    assert (walk.location, turn.action, wave.action) == ("pond", "walk-turn-left", "wave-both-hands")
    assert wave.facing[-1] == pytest.approx((walk.facing[-1] + 180.0) % 360.0, abs=0.01)  # as turned
    (walk,) = scheduler.plan("He walks to the bench while waving his left hand.", PARK).segments
    assert walk.location == "bench" and walk.layer is not None and walk.layer.action == "wave-left-hand"


def test_a_missing_motion_at_a_place_goes_there_and_is_named():
    plan = Scheduler().plan("He walks to the fountain. Then he sits on the bench.", PARK,
                            vocabulary=CAPTIONS)
    assert [(s.kind, s.location) for s in plan.segments] == [("locomotion", "fountain"), ("locomotion", "bench")]
    assert any("sits on the bench" in w and "left out" in w for w in plan.warnings)


def test_a_count_belongs_to_its_verb_and_a_turn_before_a_walk_to_a_place_is_the_walk(scheduler):
    dojo = json.loads((Path(__file__).resolve().parents[2] / "examples" / "scenes" / "dojo.json").read_text())
    # the small model hangs "times" on "dashes": the count is still the punches' alone
    plan = scheduler.plan("She turns around, dashes to the bench and punches three times.", dojo)
    assert [s.action for s in plan.segments] == ["dash", "punch", "punch", "punch"]  # the turn: the dash's path
    # "turns around and walks back to the gate": the walk's path turns the character, no turn of its own
    plan = scheduler.plan("He walks to the fountain. He turns around and walks back to the gate.", PARK)
    assert [(s.action, s.location) for s in plan.segments] == [("walk", "fountain"), ("walk", "gate")]


def test_a_continuation_without_a_length_goes_as_far_as_the_move_before(scheduler):
    plan = scheduler.plan("a person walks backward, then forward", OPEN)
    back, fwd = plan.segments
    assert (back.action, fwd.action) == ("walk-back", "walk")
    assert _local(plan, fwd.path[-1]) == pytest.approx((0.0, 0.0), abs=1e-3)


def test_the_story_names_its_character_with_a_noun(scheduler):
    dojo = json.loads((Path(__file__).resolve().parents[2] / "examples" / "scenes" / "dojo.json").read_text())
    plan = scheduler.plan("The young student walks to the mat. The student bows twice.", dojo)
    assert [s.action for s in plan.segments] == ["walk", "bow", "bow"]
    plan = scheduler.plan("The fighter walks to the punching bag while raising his right hand, then kicks it twice.",
                          dojo)  # "punching" modifies "bag": no verb
    walk, *kicks = plan.segments
    assert walk.location == "punching bag" and walk.layer is not None and [k.action for k in kicks] == ["kick"] * 2


def test_at_the_same_time_is_layered(scheduler):
    (seg,) = scheduler.plan("a person is walking and waving both hands at the same time", OPEN).segments
    assert seg.action == "walk" and seg.layer is not None and seg.layer.action.startswith("wave")


def test_a_gesture_while_standing_is_the_gesture_for_the_standing_time(scheduler):
    (seg,) = scheduler.plan("a person stands still for 5 seconds while waving", OPEN).segments
    assert seg.action == "wave-right-hand" and seg.end_s - seg.start_s == pytest.approx(5.0)
    turn = scheduler.plan("a person walks forward and then makes a u-turn", OPEN).segments[-1]
    assert turn.facing[-1] == pytest.approx(180.0)


def test_a_participle_after_a_walk_is_at_the_same_time_and_a_quarter_turn_is_90_degrees(scheduler):
    (seg,) = scheduler.plan("a person walks forward waving his hand", OPEN).segments
    assert seg.action == "walk" and seg.layer is not None and seg.layer.action == "wave-right-hand"
    (turn,) = scheduler.plan("a person makes a quarter turn to the left", OPEN).segments
    assert turn.facing[-1] == pytest.approx(90.0) and turn.path[0] == turn.path[-1]
    assert [q.value for q in quantities("half a turn, then a full turn")] == [180.0, 360.0]
    plan = scheduler.plan("a person walks 3 feet to the left", OPEN)  # feet: a unit here, not a body part
    assert _local(plan, plan.segments[-1].path[-1]) == pytest.approx((0.9144, 0.0), abs=1e-3)


def test_a_motion_verb_the_database_cannot_do_is_named():
    with pytest.raises(SchedulerError) as err:
        Scheduler().plan("a person climbs up the stairs", OPEN, vocabulary=CAPTIONS)
    assert "climb" in err.value.message


@pytest.mark.parametrize("text, gait", [("a person runs and waves at the same time", "run"),
                                        ("walking forward, a person waves his right hand", "walk")])
def test_simultaneity_said_on_either_verb_or_by_a_leading_participle(scheduler, text, gait):
    (seg,) = scheduler.plan(text, OPEN).segments
    assert seg.action == gait and seg.layer is not None and seg.layer.action.startswith("wave")


def test_a_run_then_a_turn_is_a_run_ahead_and_a_quarter_turn(scheduler):
    # only a plain walk bends into the walk-turn clip; a run keeps its gait and then turns
    plan = scheduler.plan("He runs and turns left.", OPEN)
    run, turn = plan.segments
    assert run.action == "run" and abs(_local(plan, run.path[-1])[0]) < 1e-3  # ahead, not a sidestep
    assert turn.kind == "locomotion" and (turn.facing[-1] - run.facing[-1]) % 360 == pytest.approx(90.0)
    bent = scheduler.plan("He walks slowly and then turns right.", OPEN).segments
    assert [s.action for s in bent] == ["walk-turn-right"] and bent[0].story_span == [0, 36]


def test_a_walk_to_a_place_then_a_turn_turns_there(scheduler):
    plan = scheduler.plan("He walks to the post and turns right.", OPEN)
    walk, turn = plan.segments
    assert (walk.location, walk.story_span) == ("post", [0, 20])
    assert turn.story_span == [25, 36] and (turn.facing[-1] - walk.facing[-1]) % 360 == pytest.approx(270.0)
