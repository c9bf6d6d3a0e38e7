"""The language benchmark at frame level (`storymotion eval language --frames`): the frame
measures on hand-made tracks, the check on a hand-made motion, one real generation measured
against its BVH read without the project's parser, and the quick mode through the command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evaluation.language import Prompt, quick_prompts
from evaluation.language_frames import (
    FrameLevel,
    FramesError,
    Motion,
    check_frames,
    displacement_in_start_frame,
    final_turn_deg,
    largest_excursion,
    motion_from_result,
    sampled_path_length,
    travel_speed_frames,
    wants_frames,
)
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Plan, Segment

REPO = Path(__file__).resolve().parents[2]
STORYMOTION = Path(sys.executable).with_name("storymotion")
FPS = 30.0


def _plan(segments: list[Segment], facing: float = 0.0) -> Plan:
    scene = open_floor_scene()
    return Plan(scene=scene.name, backend="rules", start_position=[0.0, 0.0], start_facing=facing,
                duration_s=segments[-1].end_s, segments=segments)


def _walk(index: int, start_s: float, end_s: float, a: list[float], b: list[float], action: str = "walk") -> Segment:
    return Segment(index=index, text=action, kind="locomotion", action=action, gait="walk", start_s=start_s,
                   end_s=end_s, path=[a, b], facing=[0.0, 0.0], duration_source="path")


def _stand(index: int, start_s: float, end_s: float, at: list[float], action: str = "stand") -> Segment:
    return Segment(index=index, text=action, kind="action", action=action, start_s=start_s, end_s=end_s,
                   path=[at, at], facing=[0.0, 0.0], duration_source="story")


def _motion(plan: Plan, hip: np.ndarray, facing: np.ndarray | None = None, picks: list[dict] | None = None) -> Motion:
    spans, t = {}, 0
    for k, s in enumerate(plan.segments):
        n = round((s.end_s - s.start_s) * FPS)
        spans[k] = (t, t + n)
        t += n
    if picks is None:
        picks = [{"segment_index": k, "hold": None} for k in range(len(plan.segments))]
    return Motion(hip, np.zeros(len(hip)) if facing is None else facing, spans, FPS, plan, picks)


def test_displacement_is_in_the_start_frame() -> None:
    hip = np.array([[1.0, 1.0], [3.0, 1.5]])  # facing +X (90): forward is +X, left is -Z
    fwd, left = displacement_in_start_frame(hip, 90.0)
    assert fwd == pytest.approx(2.0) and left == pytest.approx(-0.5)


def test_final_turn_averages_the_ends_and_wraps() -> None:
    facing = np.concatenate([np.full(10, 170.0), np.linspace(170, 190, 20), np.full(10, -170.0)])
    assert final_turn_deg(facing) == pytest.approx(20.0)  # wrapped: +20, not -340
    eased = 90.0 * (1 - np.cos(np.linspace(0, np.pi, 30))) / 2  # a turn on the spot eased into its last frame
    assert final_turn_deg(eased) == pytest.approx(90.0)
    assert final_turn_deg(eased, window=10) < 80.0  # what a longer window would read
    swing = np.concatenate([np.zeros(10), 90.0 + 8.0 * np.sin(np.arange(1, 51) * np.pi / 5)])
    assert final_turn_deg(swing, window=10) == pytest.approx(90.0, abs=1.0)


def test_the_hip_sway_within_a_step_is_not_travel() -> None:
    t = np.arange(91)
    hip = np.stack([0.03 * np.sin(t * 2 * np.pi / 15), t / FPS], axis=1)  # 1 m/s ahead, 3 cm sway a step
    assert sampled_path_length(hip) == pytest.approx(3.0, abs=0.01)
    plan = _plan([_walk(0, 0.0, 3.0, [0, 0], [0, 3])])
    assert travel_speed_frames(_motion(plan, hip)) == pytest.approx(1.0, abs=0.01)
    assert largest_excursion(np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.05]])) == pytest.approx(0.1)


def test_a_walk_that_stops_short_fails_with_the_measured_numbers() -> None:
    plan = _plan([_walk(0, 0.0, 2.0, [0, 0], [0, 2])])
    hip = np.stack([np.zeros(61), np.linspace(0.0, 1.8, 61)], axis=1)
    why, measured = check_frames({"displacement": {"forward": 2.0, "left": 0.0, "tol": 0.3}}, _motion(plan, hip), [])
    assert measured["forward_m"] == pytest.approx(1.8) and measured["end_error_m"] == pytest.approx(0.2)
    assert why and "0.20 m from the stated end" in why[0]
    hip[:, 1] = np.linspace(0.0, 1.9, 61)
    assert check_frames({"displacement": {"forward": 2.0, "left": 0.0, "tol": 0.3}}, _motion(plan, hip), [])[0] == []


def test_a_loose_distance_is_held_to_the_plan_and_to_the_prompt() -> None:
    plan = _plan([_walk(0, 0.0, 3.0, [0, 0], [0, 2.1])])  # "three steps forward": the plan says 2.1 m
    hip = np.stack([np.zeros(91), np.linspace(0.0, 2.1, 91)], axis=1)
    spec = {"displacement": {"forward": 2.0, "left": 0.0, "tol": 0.8}}
    assert check_frames(spec, _motion(plan, hip), [])[0] == []
    hip[:, 1] = np.linspace(0.0, 1.8, 91)  # within the prompt's 0.8 m, 0.3 m short of the plan
    why, measured = check_frames(spec, _motion(plan, hip), [])
    assert measured["plan_forward_m"] == pytest.approx(2.1) and "the plan's end" in why[0]


def test_speed_turn_standing_repetitions_and_obstacles() -> None:
    plan = _plan([_walk(0, 0.0, 2.0, [0, 0], [0, 2]), _stand(1, 2.0, 3.0, [0, 2])])
    hip = np.concatenate([np.stack([np.zeros(60), np.linspace(0, 2, 61)[:60]], 1), np.tile([[0.0, 2.0]], (30, 1))])
    facing = np.concatenate([np.zeros(60), np.full(30, 75.0)])
    expect = {"speed": {"mps": 1.0}, "turn": {"deg": 90}, "repetitions": {"action": ["walk"], "count": 1}}
    why, measured = check_frames(expect, _motion(plan, hip, facing), [])
    assert measured["speed_mps"] == pytest.approx(1.0, abs=0.03) and measured["turn_deg"] == pytest.approx(75.0)
    assert measured["repetitions"] == 1 and measured["standing_excursion_m"] == [0.0]
    assert why == ["turn 75 deg, the plan's 0 +- 20"]  # the prompt's 90 +- 20 holds, the plan never turns
    facing[-10:] = 60.0
    why = check_frames(expect, _motion(plan, hip, facing), [])[0]
    assert any("turn 60 deg, want 90" in w for w in why) and any("the plan's 0" in w for w in why)
    hip[70:, 0] = 0.3  # the standing hip moves 0.3 m
    assert any("standing segment 1" in w for w in check_frames({}, _motion(plan, hip), [])[0])
    held = [{"segment_index": 0, "hold": {"frames": 60}}]  # a held pose is not a played walk
    assert check_frames(expect, _motion(plan, hip, picks=held), [])[1]["repetitions"] == 0
    box = [{"kind": "circle", "center": [0.0, 1.0], "radius": 0.2}]
    why, measured = check_frames({}, _motion(plan, hip), box)
    assert measured["obstacle_frames"] > 0 and "inside an obstacle" in why[-1]


def test_a_result_without_frames_is_named() -> None:
    with pytest.raises(FramesError, match="no frames"):
        motion_from_result({"frames": [], "fps": FPS, "plan": {}}, None, (0, 1))


def test_which_prompts_are_generated() -> None:
    def prompt(expect: dict) -> Prompt:
        return Prompt("x", "c", "validation", "t", None, expect)

    assert wants_frames(prompt({"displacement": {"forward": 2.0}}))
    assert wants_frames(prompt({"no_travel": True, "error": "either"}))
    assert not wants_frames(prompt({"no_travel": True, "error": True}))
    assert not wants_frames(prompt({"segments": [{"kind": "action"}], "missing": ["jump"]}))


def _bvh_root_ground(path: Path) -> np.ndarray:
    """(T, 2) the root's X and Z position channels, read from the BVH text with no project code."""
    lines = path.read_text().splitlines()
    channels = next(line.split() for line in lines if line.strip().startswith("CHANNELS"))
    names = channels[2:]
    ix, iz = names.index("Xposition"), names.index("Zposition")
    start = next(k for k, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    rows = np.array([[float(v) for v in line.split()] for line in lines[start:] if line.strip()])
    return rows[:, [ix, iz]]


def test_one_generation_is_measured_as_its_bvh_says(real_pipeline, tmp_path) -> None:
    level = FrameLevel(real_pipeline)
    prompt = Prompt("walk-2m", "distances", "validation", "a person walks 2.0 m forward", None,
                    {"displacement": {"forward": 2.0, "left": 0.0, "tol": 0.3}})
    result = level.generate(prompt, tmp_path)
    motion = motion_from_result(result, level.skeleton, level.thighs)
    why, measured = check_frames(prompt.expect, motion, [])
    root = _bvh_root_ground(tmp_path / "walk-2m.bvh")  # the BVH is written in centimetres or metres
    scale = float(np.linalg.norm(root[-1] - root[0]) / np.linalg.norm(motion.hip[-1] - motion.hip[0]))
    dx, dz = (root[-1] - root[0]) / scale
    fwd, left = dz, dx  # the open floor's start faces +Z, its left is +X
    assert scale == pytest.approx(round(scale), rel=1e-3)  # a unit change, not a different motion
    assert fwd == pytest.approx(measured["forward_m"], abs=2e-3) and left == pytest.approx(measured["left_m"], abs=2e-3)
    assert why == [], (why, measured)


def test_quick_frames_through_the_command(motion_db) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    done = subprocess.run([str(STORYMOTION), "eval", "language", "--quick", "--frames", "--json"],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    frames = json.loads(done.stdout)["frames"]
    chosen = [p for p in quick_prompts() if wants_frames(p)]
    assert frames["prompts"] + len(frames["refused_as_allowed"]) == len(chosen) >= 5
    assert set(frames["by_category"]) <= {p.category for p in chosen}
    assert frames["right"] == sum(r["right"] for r in frames["by_category"].values())
    assert set(frames["measured"]) <= {p.id for p in chosen}
    assert all(f["why"] and "measured" in f for f in frames["failures"])
    assert frames["backend"] == "rules" and frames["plan_backends"] == ["rules"]
    assert frames["right_share"] == 1.0, frames["failures"]
