"""The language benchmark (`storymotion eval language`): its quick mode through the
real command, its checker on hand-made right and wrong plans, the start-frame displacement
against an independent second implementation, and the frozen test split's pin."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from evaluation.language import load_prompts, quick_prompts, split_digest
from evaluation.language_checks import (
    Refusal,
    check,
    facing_change,
    net_displacement,
    path_winding,
    travel_speed,
)
from proto.v1.plan import Plan, Segment

REPO = Path(__file__).resolve().parents[2]
STORYMOTION = Path(sys.executable).with_name("storymotion")
# SHA-256 of the frozen test split (evaluation.language.split_digest). A change to any test
# prompt or its expectations changes it: the test split is frozen, so add new prompts with
# `split: validation` instead (only the test split is pinned), and update this pin only with a
# note in bench/RESULTS.md.
TEST_SPLIT_SHA256 = "e4db0bd6eafc4d7300050371dce9a10db43f908b914cb2f64d8e1bf3db89d05e"
FPS = 30.0


def _loco(index: int, start_s: float, points: np.ndarray, facing: float, action: str = "walk") -> Segment:
    """A locomotion segment along `points` (N, 2), one sample per frame."""
    n = len(points)
    return Segment(index=index, text=action, kind="locomotion", action=action, gait="walk", start_s=start_s,
                   end_s=start_s + (n - 1) / FPS, path=points.round(6).tolist(), facing=[facing] * n,
                   speed_mps=1.0, duration_source="story")


def _act(index: int, start_s: float, at: list[float], action: str, facing: float = 0.0,
         seconds: float = 2.0) -> Segment:
    return Segment(index=index, text=action, kind="action", action=action, start_s=start_s, end_s=start_s + seconds,
                   path=[at], facing=[facing], duration_source="default")


def _plan(segments: list[Segment], start: list[float], facing: float) -> Plan:
    return Plan(scene="open-floor", duration_s=segments[-1].end_s, backend="rules", start_position=start,
                start_facing=facing, segments=segments)


def _straight(start: np.ndarray, facing_deg: float, metres: float, speed: float = 1.25) -> np.ndarray:
    n = max(2, round(metres / speed * FPS) + 1)
    r = math.radians(facing_deg)
    return start + np.linspace(0.0, metres, n)[:, None] * np.array([math.sin(r), math.cos(r)])


# --------------------------------------------------------------------------------------------
# the checker: a right plan passes, wrong ones fail for the right reason
# --------------------------------------------------------------------------------------------

WALK_2M = {"segments": [{"kind": "locomotion", "action": ["walk"]}], "displacement": {"forward": 2.0, "left": 0.0}}


def test_a_right_plan_passes_and_wrong_plans_fail_for_their_reason():
    start, facing = np.array([3.0, -4.0]), 30.0
    right = _plan([_loco(0, 0.0, _straight(start, facing, 2.0), facing)], start.tolist(), facing)
    assert check(WALK_2M, right) == []
    # the "walks 2.0 m forward": a 5 s loop that ends where it started
    out = _straight(start, facing, 2.5)
    loop = np.concatenate([out, out[::-1][1:]])
    why = check(WALK_2M, _plan([_loco(0, 0.0, loop, facing)], start.tolist(), facing))
    assert len(why) == 1 and why[0].startswith("forward 0.00 m")
    # 2 m, but to the left (facing 30: the character's left is the heading at 120 degrees)
    why = check(WALK_2M, _plan([_loco(0, 0.0, _straight(start, facing + 90, 2.0), facing)], start.tolist(), facing))
    assert any(w.startswith("forward 0.00") for w in why) and any(w.startswith("left 2.00") for w in why)
    # right place, wrong motion
    why = check(WALK_2M, _plan([_loco(0, 0.0, _straight(start, facing, 2.0), facing, "run")], start.tolist(), facing))
    assert why and why[0].startswith("segments:")
    # a refusal where a plan is expected
    assert check(WALK_2M, Refusal("no_actions", "story", "nothing"))[0].startswith("refused")


def test_missing_motions_must_be_named_and_never_substituted():
    expect = {"error": True, "missing": ["jump"]}
    assert check(expect, Refusal("no_actions", "story", "No motion for 'jumps' (nearest: 'kicks' 0.41).")) == []
    assert check(expect, Refusal("no_actions", "story", "The story describes no movement."))[0].startswith(
        "missing motion /jump/")
    assert check(expect, Refusal("no_actions", "scene", "jumps"))[0].startswith("error field 'scene'")
    kick = _plan([_act(0, 0.0, [0.0, 0.0], "kick")], [0.0, 0.0], 0.0)
    assert check(expect, kick)[0].startswith("planned [action:kick")
    # "a person rolls once and then runs forward": the run, the roll named, nothing in its place
    expect = {"segments": [{"kind": "locomotion", "action": ["run"]}], "missing": ["roll"], "allowed_actions": ["run"]}
    run = _loco(1, 2.0, _straight(np.zeros(2), 0.0, 5.0, 2.8), 0.0, "run")
    swapped = _plan([_act(0, 0.0, [0.0, 0.0], "kick"), run], [0.0, 0.0], 0.0)
    swapped.warnings.append("No motion for 'rolls once' in the database.")
    assert check(expect, swapped) == ["substituted: ['kick'] not among ['run'] (nor standing)"]
    silent = _plan([run.model_copy(update={"index": 0, "start_s": 0.0, "end_s": run.end_s - 2.0})], [0.0, 0.0], 0.0)
    assert check(expect, silent) == ["missing motion /roll/ not named"]


def test_repetitions_count_segments_or_a_repetitions_field():
    expect = {"repetitions": {"action": ["bow"], "count": 3}}
    three = _plan([_act(i, 2.0 * i, [0.0, 0.0], "bow") for i in range(3)], [0.0, 0.0], 0.0)
    assert check(expect, three) == []
    one = _plan([_act(0, 0.0, [0.0, 0.0], "bow", seconds=7.5)], [0.0, 0.0], 0.0)
    assert check(expect, one) == ["repetitions of ['bow']: 1, want 3"]

    class CountedSegment(Segment):  # a plan whose segments carry a repetition count
        repetitions: int = 1

    counted = _plan([CountedSegment(**_act(0, 0.0, [0.0, 0.0], "bow").model_dump(), repetitions=3)], [0.0, 0.0], 0.0)
    assert check(expect, counted) == []


def test_standing_speed_and_turn_checks():
    still = _plan([_act(0, 0.0, [1.0, 1.0], "stand", seconds=5.0)], [1.0, 1.0], 0.0)
    assert check({"segments": [{"stand": True, "duration": [4.8, 5.2]}], "only": True, "no_travel": True}, still) == []
    walked = _plan([_loco(0, 0.0, _straight(np.array([1.0, 1.0]), 0.0, 5.0), 0.0)], [1.0, 1.0], 0.0)
    why = check({"segments": [{"stand": True}], "no_travel": True}, walked)
    assert why[0].startswith("segments:") and why[1].startswith("travel 5.00 m")
    slow = _plan([_loco(0, 0.0, _straight(np.zeros(2), 0.0, 3.0, 0.5), 0.0)], [0.0, 0.0], 0.0)
    assert travel_speed(slow)[0] == pytest.approx(0.5, rel=0.02)
    assert check({"speed": {"mps": 0.5}}, slow) == [] and check({"speed": {"mps": 1.0}}, slow)
    turned = _plan([_act(0, 0.0, [0.0, 0.0], "stand", facing=350.0 + 90.0)], [0.0, 0.0], 350.0)
    assert facing_change(turned) == pytest.approx(90.0)
    assert check({"turn": {"deg": 90}}, turned) == [] and check({"turn": {"deg": -90}}, turned)
    around = _plan([_act(0, 0.0, [0.0, 0.0], "stand", facing=179.0 + 10.0)], [0.0, 0.0], 10.0)
    assert check({"turn": {"deg": 180}}, around) == []  # -181 == 179: turned around either way


def test_circles_wind_by_their_direction_and_bad_numbers_must_name_their_limit():
    t = np.linspace(0.0, 2 * math.pi, 181)
    # facing +Z at the origin, a circle to the left: centre at +X (the character's left)
    ccw = np.stack([2.0 - 2.0 * np.cos(t), 2.0 * np.sin(t)], axis=1)
    cw = ccw * np.array([-1.0, 1.0])  # mirrored through the Z axis: the same circle to the right
    left = _plan([_loco(0, 0.0, ccw, 0.0)], [0.0, 0.0], 0.0)
    right = _plan([_loco(0, 0.0, cw, 0.0)], [0.0, 0.0], 0.0)
    assert path_winding(left) == pytest.approx(360.0, abs=3.0) and path_winding(right) == pytest.approx(-360.0, abs=3.0)
    assert check({"winding": {"dir": "ccw"}}, left) == [] and check({"winding": {"dir": "cw"}}, right) == []
    assert check({"winding": {"dir": "cw"}}, left)[0].startswith("path winds 358 deg")
    straight = _plan([_loco(0, 0.0, _straight(np.zeros(2), 0.0, 6.0), 0.0)], [0.0, 0.0], 0.0)
    assert check({"winding": {"dir": "any"}}, straight)[0].startswith("path winds 0")
    expect = {"error": True, "message": ["limit|at most"]}
    assert check(expect, Refusal("invalid_distance", "story", "1e9 metres: the limit is 1,000 m.")) == []
    assert check(expect, Refusal("no_actions", "story", "The story describes no movement."))[0].startswith(
        "error message does not say")


# --------------------------------------------------------------------------------------------
# the displacement metric against a second implementation
# --------------------------------------------------------------------------------------------


def _displacement_by_angles(start: list[float], facing_deg: float, end: list[float]) -> tuple[float, float]:
    """Second implementation: the bearing of the move in the facing convention (atan2(x, z):
    0 = +Z, 90 = +X) against the start facing; forward = r cos(bearing - facing), left =
    r cos(bearing - (facing + 90)) as facing +Z the character's left is +X."""
    dx, dz = end[0] - start[0], end[1] - start[1]
    r, bearing = math.hypot(dx, dz), math.degrees(math.atan2(dx, dz))
    rel = math.radians(bearing - facing_deg)
    return r * math.cos(rel), r * math.sin(rel)


def test_net_displacement_agrees_with_an_independent_implementation():
    rng = np.random.default_rng(23)
    for _ in range(200):
        start, facing = rng.uniform(-40, 40, 2), float(rng.uniform(-720, 720))
        end = start + rng.uniform(-20, 20, 2)
        path = np.stack([start, (start + end) / 2 + rng.normal(0, 3, 2), end])
        plan = _plan([_loco(0, 0.0, path, facing)], start.round(6).tolist(), facing)
        ours = net_displacement(plan)
        theirs = _displacement_by_angles(plan.start_position, facing, plan.segments[-1].path[-1])
        assert ours == pytest.approx(theirs, abs=1e-9)
    # facing +X (90), a step to +Z is a step to the right; facing +Z (0), +X is left
    assert net_displacement(_plan([_act(0, 0.0, [0.0, 1.0], "bow")], [0.0, 0.0], 90.0)) == pytest.approx((0.0, -1.0))
    assert net_displacement(_plan([_act(0, 0.0, [1.0, 0.0], "bow")], [0.0, 0.0], 0.0)) == pytest.approx((0.0, 1.0))


# --------------------------------------------------------------------------------------------
# the prompts and their splits
# --------------------------------------------------------------------------------------------


def test_prompts_cover_the_categories_and_the_test_split_is_frozen():
    prompts = load_prompts("all")
    assert len(prompts) >= 150 and len({p.id for p in prompts}) == len(prompts)
    cats = Counter(p.category for p in prompts)
    assert set(cats) == {"short", "counts", "distances", "speeds", "directions", "standing", "while", "missing",
                         "stories", "bad_input"}
    for cat in cats:
        splits = Counter(p.split for p in prompts if p.category == cat)
        assert splits["validation"] >= 3 and splits["test"] >= 6, cat
    assert {p.scene for p in prompts if p.category == "stories"} <= {"park", "plaza", "apartment", "dojo"}
    assert all(p.scene is None for p in prompts if p.category != "stories")
    validation, test = load_prompts("validation"), load_prompts("test")
    assert {p.id for p in validation}.isdisjoint({p.id for p in test})
    assert len(validation) + len(test) == len(prompts)
    assert split_digest(test) == TEST_SPLIT_SHA256, "the frozen test split changed: add prompts instead"
    with pytest.raises(ValueError):
        load_prompts("train")


def test_a_prompt_stated_validation_leaves_the_positions_and_the_test_split_alone(tmp_path):
    rows = [f'    - {{id: p{i}, text: "a person bows", expect: {{no_travel: true}}}}' for i in range(6)]
    base = tmp_path / "base.yaml"
    base.write_text("categories:\n  short:\n" + "\n".join(rows) + "\n")
    added = tmp_path / "added.yaml"
    extra = ['    - {id: v1, split: validation, text: "a person kicks", expect: {no_travel: true}}',
             '    - {id: v2, split: validation, text: "a person nods", expect: {no_travel: true}}']
    added.write_text("categories:\n  short:\n" + "\n".join(rows + extra) + "\n")
    assert split_digest(load_prompts("test", base)) == split_digest(load_prompts("test", added))
    assert [p.id for p in load_prompts("validation", added)] == ["p0", "p3", "v1", "v2"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("categories:\n  short:\n" + rows[0].replace("id: p0,", "id: p0, split: test,") + "\n")
    with pytest.raises(ValueError, match="split"):
        load_prompts("all", bad)


def test_a_typo_in_an_expectation_is_refused(tmp_path):
    bad = tmp_path / "prompts.yaml"
    bad.write_text('categories:\n  short:\n    - {id: a, text: "a person bows", expect: {no_travle: true}}\n')
    with pytest.raises(ValueError, match="no_travle"):
        load_prompts("all", bad)


# --------------------------------------------------------------------------------------------
# the quick mode through the real command
# --------------------------------------------------------------------------------------------


def test_quick_mode_through_the_command_prints_one_json_object(motion_db):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    done = subprocess.run([str(STORYMOTION), "eval", "language", "--quick", "--timing", "--json"],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    quick = quick_prompts()
    assert out["split"] == "quick" and out["backend"] == "rules" and out["prompts"] == len(quick) == 10
    assert set(out["by_category"]) == {p.category for p in quick}
    assert out["right"] == sum(r["right"] for r in out["by_category"].values())
    assert out["right_share"] == pytest.approx(out["right"] / out["prompts"], abs=1e-4)
    assert len(out["failures"]) == out["prompts"] - out["right"]
    assert out["fallbacks"] == 0 and out["plan_backends"] == ["rules"] and out["fallback_reasons"] == {}
    spans = out["segments"]  # the rules parser says where each segment came from
    assert 0 < spans["with_story_span"] <= spans["segments"] and 0 <= spans["layered"] <= spans["segments"]
    timing = out["timing"]
    assert 0 < timing["plan_s_per_1000_words"] < 60 and timing["plan_target_s"] == 0.5
    cli = timing["cli_plan_one_sentence"]
    assert cli["runs"] == 5 and 0 < cli["cpu_median_s"] and 0 < cli["wall_median_s"] < 120
    assert cli["command"].startswith("storymotion plan ") and cli["target_s"] == 2.0
    assert all(f["why"] and f["id"] in {p.id for p in quick} for f in out["failures"])
    bad = subprocess.run([str(STORYMOTION), "eval", "language", "--split", "train"], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=120)
    assert bad.returncode == 2 and "--split" in bad.stderr
