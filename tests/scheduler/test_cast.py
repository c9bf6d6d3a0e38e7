"""Stories with several characters (planning): the cast and whose each clause is,
one timed plan per character on one clock, the ties between tracks, hips kept apart, bad
input; and a story of one character planned exactly as before."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from proto.v1.cast import CastPlan
from proto.v1.plan import Plan, Scene
from services.scheduler.app import create_app
from services.scheduler.domain import Scheduler
from services.scheduler.domain.cast_spacing import SPACING_MARGIN_M, min_separation
from services.scheduler.domain.characters import read_cast
from services.scheduler.domain.errors import TooManyCharacters, UnknownCharacter
from services.scheduler.domain.geometry import inside_bounds, points_clearance
from services.scheduler.domain.language_model import shared_language
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.obstacles import obstacle_set
from services.scheduler.domain.sampling import plan_position_at
from tests.scheduler.conftest import REPO, load_scene_dict

CLEARANCE = 0.3


def _cast(scheduler: Scheduler, story: str, scene: str = "park") -> CastPlan:
    out = scheduler.plan_story(story, load_scene_dict(scene))
    assert isinstance(out, CastPlan), story
    return out


def _plans(cast: CastPlan) -> dict[str, Plan]:
    return {m.name: m.plan for m in cast.characters}


def _pos(plan: Plan, t: float) -> np.ndarray:
    s = plan_position_at(plan, t)
    return np.array([s.x, s.z])


def _check_track(plan: Plan, scene: Scene, duration: float) -> None:
    """A member's plan is a complete single-character Plan: strict round trip, contiguous from
    0 to the cast's end, on frames, continuous, inside the bounds and clear of obstacles."""
    assert Plan.model_validate_json(plan.model_dump_json()) == plan
    obs = obstacle_set(scene)
    t, prev = 0.0, np.asarray(plan.start_position)
    for i, seg in enumerate(plan.segments):
        assert seg.index == i and seg.start_s == pytest.approx(t) and seg.end_s > seg.start_s
        assert abs(seg.start_s * plan.fps - round(seg.start_s * plan.fps)) < 1e-6
        path = np.asarray(seg.path)
        if seg.kind == "locomotion":
            assert len(path) == round((seg.end_s - seg.start_s) * plan.fps) + 1
        assert np.linalg.norm(path[0] - prev) <= 1e-3
        assert np.all(inside_bounds(path, obs)) and np.all(points_clearance(path, obs) >= CLEARANCE - 1e-3)
        prev, t = path[-1], seg.end_s
    assert plan.duration_s == pytest.approx(duration)


# ------------------------------------------------------------------ one character: as before


def test_stories_of_one_character_plan_byte_for_byte_as_before(scheduler, stories):
    texts = [(s["story"], s["scene"]) for s in stories]
    texts += [((REPO / "examples" / "stories" / f"{n}.txt").read_text(), n) for n in ("park", "plaza")]
    for story, scene in texts:
        got = scheduler.plan_story(story, load_scene_dict(scene))
        assert isinstance(got, Plan), story[:60]
        assert got.model_dump_json() == scheduler.plan(story, load_scene_dict(scene)).model_dump_json()


# ------------------------------------------------------------------ the cast


def _reading(story: str, scene: str = "park"):
    return read_cast(story, shared_language(), LocationIndex(Scene.model_validate(load_scene_dict(scene))), 6)


def test_names_and_people_are_characters_and_pronouns_resolve_by_gender():
    r = _reading("The old man walks to the bench. A child runs to the fountain. He waves and she bows.")
    assert [c.name for c in r.characters] == ["the old man", "a child"]
    assert r.characters[0].style == "old"
    he, she = r.clauses[2], r.clauses[3]
    assert he.subjects == ["the old man"] and "he" in r.characters[0].mentions
    assert she.subjects == ["a child"]  # a child of no stated gender takes 'she' when the man cannot
    r = _reading("Leo walks to the pond. Mia jogs to the gate. Then he bows to her.")
    assert r.clauses[-1].subjects == ["Leo"] and r.clauses[-1].interactions[0].others == ["Mia"]
    assert r.clauses[-1].text == "he bows"  # what the one-character reader reads


def test_they_the_other_and_people_met_as_objects():
    r = _reading("Anna walks to the flower bed and Ben walks to the fountain. Anna waves. The other bows. "
                 "Then they meet at the gate.")
    assert [c.subjects for c in r.clauses] == [["Anna"], ["Ben"], ["Anna"], ["Ben"], ["Anna", "Ben"]]
    assert r.clauses[-1].interactions[0].kind == "meet" and r.clauses[-1].interactions[0].place == "gate"
    # someone first met as an object is not of the cast: a one-character story, as before
    r = _reading("Leo calls out to a friend for three seconds. The friend waves back. Leo runs to the gate.")
    assert [c.name for c in r.characters] == ["Leo"] and r.clauses[1].subjects == []


def test_connectives_say_when_a_clause_starts():
    r = _reading("Anna waits at the bench while Ben runs to the fountain. After Ben leaves, Anna waves. "
                 "Meanwhile, Carl dances.")
    rel = [(c.subjects, c.relation, c.partner) for c in r.clauses]
    assert rel == [(["Anna"], "clock", None), (["Ben"], "with", 0), (["Ben"], "after", 3), (["Anna"], "sentence", None),
                   (["Carl"], "with", 2)]


# ------------------------------------------------------------------ tracks on one clock


def test_every_track_is_a_whole_plan_from_its_own_start(scheduler):
    scene = Scene.model_validate(load_scene_dict("park"))
    cast = _cast(scheduler, "Anna walks to the kiosk. Ben runs to the pond. Carl walks to the statue and bows.")
    assert [m.name for m in cast.characters] == ["Anna", "Ben", "Carl"]
    starts = [np.asarray(m.plan.start_position) for m in cast.characters]
    assert all(np.linalg.norm(a - b) >= 1.0 for i, a in enumerate(starts) for b in starts[i + 1:])
    assert np.allclose(starts[0], scene.start.position)
    for m in cast.characters:
        _check_track(m.plan, scene, cast.duration_s)
    # one sentence after the other: Ben sets off when Anna has arrived
    anna, ben = _plans(cast)["Anna"], _plans(cast)["Ben"]
    walk = next(s for s in anna.segments if s.location == "kiosk")
    run = next(s for s in ben.segments if s.action == "run")
    assert run.start_s == pytest.approx(walk.end_s)


def test_scene_starts_place_the_characters(scheduler):
    scene = load_scene_dict("park") | {"starts": {"ben": {"position": [5, -10], "facing": 90}}}
    cast = scheduler.plan_story("Anna walks to the gate. Ben walks to the pond.", scene)
    ben = _plans(cast)["Ben"]
    assert ben.start_position == [5, -10] and ben.start_facing == 90


def test_while_starts_together_and_a_wait_lasts_as_long(scheduler):
    cast = _cast(scheduler, "Anna waits at the bench while Ben walks to the gate.")
    anna, ben = _plans(cast)["Anna"], _plans(cast)["Ben"]
    assert anna.segments[0].start_s == ben.segments[0].start_s == 0
    wait = next(s for s in anna.segments if s.action == "stand" and s.duration_source != "fill")
    walk = next(s for s in ben.segments if s.location == "gate")
    assert wait.end_s == pytest.approx(max(walk.end_s, wait.end_s))


def test_after_someone_leaves_starts_when_their_part_ends(scheduler):
    cast = _cast(scheduler, "Anna walks to the pond. After Anna leaves, Ben walks to the statue.")
    anna, ben = _plans(cast)["Anna"], _plans(cast)["Ben"]
    walk = next(s for s in ben.segments if s.location == "statue")
    assert walk.start_s >= next(s for s in anna.segments if s.location == "pond").end_s - 1e-9


def test_meet_both_arrive_together_apart_and_facing_each_other(scheduler):
    cast = _cast(scheduler, "Ben walks to the kiosk. Anna walks to the playground. Then Anna and Ben meet at the "
                 "fountain and bow.")
    meet = next(i for i in cast.interactions if i.kind == "meet")
    plans = _plans(cast)
    a, b = plans[meet.character].segments[meet.segment], plans[meet.other].segments[meet.other_segment]
    assert a.location == b.location == "fountain" and abs(a.end_s - b.end_s) <= 1 / 30 + 1e-9
    pa, pb = np.asarray(a.path[-1]), np.asarray(b.path[-1])
    assert 1.0 <= np.linalg.norm(pa - pb) <= 1.5
    bows = {n: next(s for s in p.segments if s.action == "bow") for n, p in plans.items()}
    for n, seg in bows.items():
        other = pb if n == meet.character else pa
        d = other - np.asarray(seg.path[0])
        want = np.degrees(np.arctan2(d[0], d[1])) % 360
        assert abs((seg.facing[0] - want + 180) % 360 - 180) < 20, n


def test_follow_keeps_behind_on_the_leaders_path(scheduler):
    cast = _cast(scheduler, "Anna walks to the kiosk. Ben follows her.")
    tie = next(i for i in cast.interactions if i.kind == "follow")
    plans = _plans(cast)
    seg = plans["Ben"].segments[tie.segment]
    gaps = [np.linalg.norm(_pos(plans["Ben"], t) - _pos(plans["Anna"], t))
            for t in np.arange(seg.start_s + 2, seg.end_s, 0.5)]
    assert min(gaps) >= SPACING_MARGIN_M and np.median(gaps) <= 3.0
    end = np.linalg.norm(np.asarray(seg.path[-1]) - np.asarray(plans["Anna"].segments[-1].path[-1]))
    assert 1.0 <= end <= 2.0


def test_walk_to_someone_stops_short_and_faces_them(scheduler):
    cast = _cast(scheduler, "Ben walks to the oak tree. Anna walks to Ben and bows to him.")
    plans = _plans(cast)
    walk = next(i for i in cast.interactions if i.kind == "walk_to")
    end = np.asarray(plans["Anna"].segments[walk.segment].path[-1])
    ben = _pos(plans["Ben"], walk.at_s)
    assert 0.8 <= np.linalg.norm(end - ben) <= 1.6
    face = next(i for i in cast.interactions if i.kind == "face")
    assert face.character == "Anna" and face.other == "Ben"
    assert plans["Anna"].segments[face.segment].action == "bow"


def test_hips_stay_apart_where_paths_cross_and_places_are_shared(scheduler):
    for story, scene in [("Anna and Ben walk to the kiosk. Then Anna waves and Ben bows.", "park"),
                         ("Anna walks to the cafe. Ben runs to the bus stop. Carl walks to the bike rack. Dana "
                          "dances at the stage for six seconds.", "plaza"),
                         ("Anna walks to the gate while Ben walks to the fountain. Then Ben runs to the statue and "
                          "Anna runs to the oak tree.", "park"),
                         # a timed run goes nowhere in particular (no route round him): he steps out of its way
                         ("Ben walks to the fountain. Anna walks to Ben. Then Anna runs for ten seconds.", "park")]:
        cast = _cast(scheduler, story, scene)
        sep, *_ = min_separation(_plans(cast))
        assert sep >= SPACING_MARGIN_M - 1e-6, (story, sep, cast.warnings)


@pytest.mark.parametrize("story", [
    # the first rounds of bench/characters/stress.yaml's d04 and d06: meetings and walks to someone
    # back to back, no standing time between them to take a wait back out of
    "Anna walks to the statue. Ben walks to Anna and bows to her. Then they meet at the flower bed. "
    "Anna walks to the fountain. Ben walks to Anna and bows to her. Then they meet at the pond.",
    "Anna walks to the gate. Ben walks to Anna and bows to her. Then they meet at the pond. "
    "Anna walks to the bench. Ben walks to Anna and bows to her. Then they meet at the statue. "
    "Anna walks to the playground. Ben walks to Anna and bows to her. Then they meet at the oak tree.",
])
def test_back_to_back_ties_move_later_together_and_keep_hips_apart(scheduler, story):
    cast = _cast(scheduler, story)
    plans = _plans(cast)
    sep, *_ = min_separation(plans)
    assert sep >= SPACING_MARGIN_M - 1e-6, (sep, cast.warnings)
    meets = [i for i in cast.interactions if i.kind == "meet"]
    assert len(meets) == story.count("meet at")
    for m in meets:  # a wait or a detour before a meeting moves the other's walk there with it
        a, b = plans[m.character].segments[m.segment], plans[m.other].segments[m.other_segment]
        assert abs(a.end_s - b.end_s) <= 1e-6 and a.location == b.location == m.place
    for w in (i for i in cast.interactions if i.kind == "walk_to"):  # and they are still there on arrival
        seg = plans[w.character].segments[w.segment]
        gap = np.linalg.norm(np.asarray(seg.path[-1]) - _pos(plans[w.other], seg.end_s))
        assert 0.95 <= gap <= 1.6, (w, gap)
        assert np.linalg.norm(_pos(plans[w.other], seg.end_s + 2.5) - _pos(plans[w.other], seg.end_s)) < 1e-6


# ------------------------------------------------------------------ bad input, the service, the LLM


def test_too_many_characters_and_unknown_ones_are_named(scheduler):
    with pytest.raises(TooManyCharacters) as too_many:
        scheduler.plan_story("Anna waves. Bob bows. Cy runs. Di kicks. Ed dances. Flo bows. Gus waves.",
                             load_scene_dict("park"))
    assert "7 characters" in too_many.value.message and "Gus" in too_many.value.message
    assert too_many.value.status == 422 and too_many.value.field == "story"
    with pytest.raises(UnknownCharacter) as nobody:
        scheduler.plan_story("Anna waves. Ben bows to him.", load_scene_dict("park"))
    assert "'him'" in nobody.value.message and "Anna, Ben" in nobody.value.message


def test_the_service_returns_a_cast_plan_and_names_bad_characters(scheduler):
    client = TestClient(create_app(scheduler))
    ok = client.post("/v1/plan", json={"story": "Anna waves. Then Ben bows to her.", "scene": load_scene_dict("park")})
    assert ok.status_code == 200 and ok.json()["kind"] == "cast"
    assert [m["name"] for m in ok.json()["characters"]] == ["Anna", "Ben"]
    one = client.post("/v1/plan", json={"story": "Anna waves.", "scene": load_scene_dict("park")})
    assert one.status_code == 200 and "kind" not in one.json() and one.json()["segments"]
    bad = client.post("/v1/plan", json={"story": "Anna waves. Ben bows to him."})
    assert bad.status_code == 422
    assert bad.json()["error"]["type"] == "unknown_character" and bad.json()["error"]["field"] == "story"


def test_sampling_every_frame_at_once_agrees_with_the_plan_sampler(scheduler):
    from services.scheduler.domain.sampling import plan_positions_at

    cast = _cast(scheduler, "Anna walks to the kiosk. Ben follows her. Then Anna waves at Ben.")
    rng = np.random.default_rng(0)
    for plan in _plans(cast).values():
        times = np.concatenate([rng.uniform(-1, plan.duration_s + 1, 300), [0.0, plan.duration_s],
                                [s.start_s for s in plan.segments]])
        want = np.array([[plan_position_at(plan, t).x, plan_position_at(plan, t).z] for t in times])
        assert np.allclose(plan_positions_at(plan, times), want, atol=1e-9)


def test_storymotion_plan_prints_every_track_and_the_ties():
    from typer.testing import CliRunner

    from storymotion.cli import build_cli

    runner, cli = CliRunner(), build_cli()
    story = "Anna waits at the bench while Ben runs to the fountain; then they meet at the gate."
    r = runner.invoke(cli, ["plan", "--text", story, "--scene-name", "park"])
    assert r.exit_code == 0, r.output
    assert "Anna (from (0, -12)" in r.stdout and "Ben (from" in r.stdout
    assert "Anna meet Ben at the gate" in r.stdout and "2 characters" in r.stdout
    r = runner.invoke(cli, ["plan", "--text", story, "--scene-name", "park", "--json"])
    cast = CastPlan.model_validate_json(r.stdout.strip().splitlines()[-1])
    assert [m.name for m in cast.characters] == ["Anna", "Ben"]
    seven = "Anna waves. Bob bows. Cy runs. Di kicks. Ed dances. Flo bows. Gus waves."
    r = runner.invoke(cli, ["plan", "--text", seven, "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout.splitlines()[0])["error"]["type"] == "too_many_characters"


def test_spacing_steps_aside_from_someone_standing_where_a_walk_ends():
    from proto.v1.plan import Segment
    from services.scheduler.domain.cast_spacing import keep_apart

    def walk(a, b, n):
        path = np.linspace(a, b, n + 1).round(4).tolist()
        return Segment(index=0, text="walk", kind="locomotion", action="walk", gait="walk", start_s=0,
                       end_s=n / 30, path=path, facing=[90.0] * (n + 1), duration_source="path", speed_mps=1.0)

    def stand(i, at, start, end):
        return Segment(index=i, text="stand", kind="action", action="stand", start_s=start, end_s=end, path=[at],
                       facing=[0.0], duration_source="fill")

    anna = Plan(scene="park", duration_s=8, backend="rules", start_position=[-4.0, 8.0], start_facing=90,
                segments=[walk([-4.0, 8.0], [0.0, 8.0], 120), stand(1, [0.0, 8.0], 4, 8)])
    ben = Plan(scene="park", duration_s=8, backend="rules", start_position=[0.3, 8.0], start_facing=0,
               segments=[stand(0, [0.3, 8.0], 0, 8)])
    plans, notes = keep_apart({"Anna": anna, "Ben": ben}, [], CLEARANCE, Scene.model_validate(load_scene_dict("park")))
    sep, *_ = min_separation(plans)
    assert sep >= SPACING_MARGIN_M - 1e-6 and notes == []
    assert np.linalg.norm(np.asarray(plans["Anna"].segments[0].path[-1]) - [0.3, 8.0]) >= SPACING_MARGIN_M
    _check_track(plans["Anna"], Scene.model_validate(load_scene_dict("park")), plans["Anna"].duration_s)


def test_each_character_keeps_the_style_its_words_give_it(scheduler):
    cast = _cast(scheduler, "The old man walks to the bench. A child runs to the fountain. He waves and she bows.")
    plans = _plans(cast)
    assert [m.style for m in cast.characters] == ["old", "childish"]
    assert {s.style for s in plans["the old man"].segments if s.duration_source != "fill"} == {"old"}
    assert {s.style for s in plans["a child"].segments if s.duration_source != "fill"} == {"childish"}


def test_following_to_a_place_takes_the_leader_there_and_walking_with_someone_takes_both(scheduler):
    cast = _cast(scheduler, "Anna waves. Ben follows her to the gate.")
    plans = _plans(cast)
    assert any(s.location == "gate" for s in plans["Anna"].segments)
    assert any(i.kind == "follow" and i.character == "Ben" for i in cast.interactions)
    cast = _cast(scheduler, "Anna walks with Ben to the pond. Then Carl waves at them.")
    plans = _plans(cast)
    assert all(any(s.location == "pond" for s in plans[n].segments) for n in ("Anna", "Ben"))
    assert not any(s.location == "pond" for s in plans["Carl"].segments)


def test_a_start_in_an_obstacle_is_a_422_naming_it(scheduler):
    from services.scheduler.domain.errors import InvalidScene

    scene = load_scene_dict("park") | {"starts": {"Ben": {"position": [0, 0]}}}  # in the fountain
    with pytest.raises(InvalidScene) as bad:
        scheduler.plan_story("Anna waves. Ben bows.", scene)
    assert bad.value.field == "scene.starts.Ben.position" and "the start of Ben" in bad.value.message


def test_groups_asides_unknown_names_and_doing_the_same():
    r = _reading("Anna and her friend Ben walk to the bench. Ben, too, waves. Then Anna waves and Ben bows.")
    assert [c.subjects for c in r.clauses] == [["Anna", "Ben"], ["Ben"], ["Anna"], ["Ben"]]
    assert r.clauses[0].text == "They walk to the bench"
    r = _reading("Zara walks to the kiosk and Quentin runs to the pond. She waves at him.")
    assert r.clauses[-1].subjects == ["Zara"] and r.clauses[-1].interactions[0].others == ["Quentin"]
    r = _reading("Anna waves at Carl. Ben does the same. Carl bows.")
    assert r.clauses[1].text == "Ben waves" and r.clauses[1].interactions[0].others == ["Carl"]


def test_a_counted_group_is_a_character_each_and_they_is_the_group(scheduler):
    r = _reading("The two friends walk to the fountain. Then they wave. The second friend bows.")
    assert [c.name for c in r.characters] == ["the first friend", "the second friend"]
    assert [c.subjects for c in r.clauses] == [["the first friend", "the second friend"]] * 2 + [["the second friend"]]
    cast = _cast(scheduler, "Three children run to the playground. Then they walk to the pond.")
    assert [m.name for m in cast.characters] == ["the first child", "the second child", "the third child"]
    for m in cast.characters:  # each its own track, in a child's style, to both places
        assert [s.location for s in m.plan.segments if s.kind == "locomotion"] == ["playground", "pond"]
        assert {s.style for s in m.plan.segments if s.kind == "locomotion"} == {"childish"}
    r = _reading("Anna and Ben walk to the kiosk. Then one of them runs to the gate and the other waves.")
    assert [c.subjects for c in r.clauses] == [["Anna", "Ben"], ["Anna"], ["Ben"]]
    # a count of things, or people met as objects, is no cast
    assert isinstance(scheduler.plan_story("Anna walks two steps.", load_scene_dict("park")), Plan)
    assert isinstance(scheduler.plan_story("He walks past two men to the bench.", load_scene_dict("park")), Plan)
    with pytest.raises(TooManyCharacters):
        scheduler.plan_story("Anna and six friends walk to the bench.", load_scene_dict("park"))


def test_a_place_whose_words_look_like_a_name_is_a_place_not_a_character():
    scene = load_scene_dict("park")
    scene["locations"].append({"name": "Peter Pan statue", "aliases": ["Peter Pan"], "position": [1, 1], "facing": 0})
    index = LocationIndex(Scene.model_validate(scene))
    r = read_cast("Anna walks to the Peter Pan statue. Ben follows Anna to the Peter Pan. They meet at the Peter Pan.",
                  shared_language(), index, 6)
    assert [c.name for c in r.characters] == ["Anna", "Ben"]
    ties = [(t.kind, t.place) for c in r.clauses for t in c.interactions]
    assert ties == [("follow", "Peter Pan statue"), ("meet", "Peter Pan statue")]
    r = read_cast("Anna walks to the bench. Ben walks to the gate. They meet at the fountain's edge.",
                  shared_language(), index, 6)
    assert [t.place for c in r.clauses for t in c.interactions if t.kind == "meet"] == ["fountain"]
