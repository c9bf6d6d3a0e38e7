"""The several-characters benchmark (`storymotion eval characters`): the stories file,
the frozen test split, the scorer on hand-made plans, and the quick mode through the command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from evaluation.characters import (
    FROZEN_TEST_SHA256,
    load_stories,
    score_story,
    split_digest,
)
from proto.v1.cast import CastMember, CastPlan, Interaction
from proto.v1.plan import Plan, Segment

REPO = Path(__file__).resolve().parents[2]
STORYMOTION = Path(sys.executable).with_name("storymotion")


def test_stories_have_two_to_four_characters_and_the_test_split_is_frozen():
    stories = load_stories("all")
    assert len(stories) >= 20 and len({s.id for s in stories}) == len(stories)
    assert all(2 <= len(s.characters) <= 4 for s in stories)
    validation, test = load_stories("validation"), load_stories("test")
    assert len(validation) >= 10 and len(test) >= 10 and len(validation) + len(test) == len(stories)
    assert split_digest(test) == FROZEN_TEST_SHA256, "the frozen test split changed: add stories instead"
    assert sum(len(s.meets) for s in test) >= 2 and sum(len(s.follows) for s in test) >= 2
    assert all(v["who"] in s.characters for s in stories for v in s.verbs)


def _seg(i: int, start: float, end: float, action: str, at: list[float], location: str | None = None,
         kind: str = "action", to: list[float] | None = None) -> Segment:
    n = int(round((end - start) * 30))
    path = [at] if kind == "action" else [list(p) for p in np.linspace(at, to, n + 1)]
    return Segment(index=i, text=action, kind=kind, action=action, start_s=start, end_s=end, location=location,
                   path=path, facing=[0.0] * len(path), duration_source="default" if kind == "action" else "path")


def _plan(segs: list[Segment]) -> Plan:
    return Plan(scene="park", duration_s=segs[-1].end_s, backend="rules", start_position=segs[0].path[0],
                start_facing=0.0, segments=segs)


def test_the_scorer_counts_verbs_per_character_meets_and_separation():
    story = next(s for s in load_stories("validation") if s.id == "v01-wait-while-run-meet")
    anna = _plan([_seg(0, 0, 2, "stand", [10, 0], "bench"),
                  _seg(1, 2, 4, "walk", [10, 0], "gate", "locomotion", [0.6, 13.5])])
    ben = _plan([_seg(0, 0, 2, "run", [1, -12], "fountain", "locomotion", [0, -2.5]),
                 _seg(1, 2, 3.8, "walk", [0, -2.5], "gate", "locomotion", [-0.6, 13.5]),
                 _seg(2, 3.8, 4, "stand", [-0.6, 13.5])])
    cast = CastPlan(scene="park", duration_s=4, backend="rules",
                    characters=[CastMember(name="Anna", plan=anna), CastMember(name="Ben", plan=ben)],
                    interactions=[Interaction(kind="meet", character="Anna", other="Ben", segment=1, other_segment=1,
                                              place="gate")])
    row = score_story(story, cast)
    assert row["verbs_right"] == 2 and row["cast_right"] and row["meets_found"] == 1
    assert row["meet_arrival_diff_s"] == [0.2] and row["min_plan_hip_separation_m"] > 1.0
    # the same verbs given to the wrong character are counted as such
    swapped = cast.model_copy(update={"characters": [CastMember(name="Anna", plan=ben),
                                                     CastMember(name="Ben", plan=anna)]})
    row = score_story(story, swapped)
    assert row["verbs_right"] == 0 and row["verbs_wrong_character"] == 2
    frames = {"Anna": np.zeros((5, 2)), "Ben": np.array([[0.2, 0.0]] * 5)}
    assert score_story(story, cast, frames)["frames_below_min"] == 5
    # a character the asked-for backend gave no plan (the rules read it): its verbs are not that backend's
    row = score_story(story, cast, fell_back=frozenset({"Ben"}))
    assert row["verbs_right"] == 1 and row["verbs_right_by_fallback"] == 1
    assert any("read by the rules" in w and w.startswith("Ben:") for w in row["why"]), row["why"]


def test_quick_mode_through_the_command_prints_one_json_object():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    done = subprocess.run([str(STORYMOTION), "eval", "characters", "--quick", "--json"], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    assert out["quick"] and out["stories"] == 3 and out["test_split_frozen"]
    assert out["verbs_right_share"] >= 0.9 and out["meets_within_0_5_s"] == out["meets"] >= 1
    assert out["min_plan_hip_separation_m"] >= 0.5 and out["plan_frames_below_min"] == 0
    single = out["single_character"]
    assert single["stories"] == 3 and single["unchanged"] == 3 and single["changed"] == []
    bad = subprocess.run([str(STORYMOTION), "eval", "characters", "--split", "train"], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=120)
    assert bad.returncode == 2 and "--split" in bad.stderr
    bad = subprocess.run([str(STORYMOTION), "eval", "characters", "--backend", "gpt"], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=120)
    assert bad.returncode == 2 and "--backend" in bad.stderr


def test_the_stress_file_loads_and_a_pairs_meetings_are_matched_in_order():
    stress = load_stories("all", REPO / "bench" / "characters" / "stress.yaml")
    assert len(stress) >= 3 and all(len(s.meets) == 25 and s.characters == ["Anna", "Ben"] for s in stress)
    assert not {s.id for s in stress} & {s.id for s in load_stories("all")}
    story = next(s for s in load_stories("validation") if s.id == "v01-wait-while-run-meet")
    story = type(story)(story.id, story.split, story.scene, story.text, story.characters,
                        meets=[["Anna", "Ben", "gate"], ["Anna", "Ben", "pond"]])
    anna = _plan([_seg(0, 0, 2, "walk", [10, 0], "gate", "locomotion", [0.6, 13.5]),
                  _seg(1, 2, 4, "walk", [0.6, 13.5], "pond", "locomotion", [-8.5, 2.4])])
    ben = _plan([_seg(0, 0, 2, "walk", [1, -12], "gate", "locomotion", [-0.6, 13.5]),
                 _seg(1, 2, 3.5, "walk", [-0.6, 13.5], "pond", "locomotion", [-9.5, 3.2]),
                 _seg(2, 3.5, 4, "stand", [-9.5, 3.2])])
    meets = [Interaction(kind="meet", character="Anna", other="Ben", segment=i, other_segment=i, place=p)
             for i, p in enumerate(["gate", "pond"])]
    cast = CastPlan(scene="park", duration_s=4, backend="rules", interactions=meets,
                    characters=[CastMember(name="Anna", plan=anna), CastMember(name="Ben", plan=ben)])
    row = score_story(story, cast)
    assert row["meets_found"] == 2 and row["meet_arrival_diff_s"] == [0.0, 0.5]
