"""The frame-level measures of a story with several characters (evaluation.cast_frames)."""

from __future__ import annotations

import numpy as np

from evaluation.cast_frames import cast_frame_measures, cost_side_by_side, generate_cast_files, score_cast
from evaluation.stories import FOOT_NAMES, foot_rest_heights
from proto.v1.cast import CastMember, CastPlan
from proto.v1.gateway import GenerateRequest
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan_input import PlanInput


def _pick(segment: int, clip: int, start: int, n: int, hold: bool = False) -> dict:
    return {"segment_index": segment, "output_start_frame": start, "hold": "held" if hold else None,
            "clip": {"clip_id": clip, "start": 0, "stop": 1 if hold else n, "hold_frames": n if hold else None}}


def _character(name: str, picks: list[dict], sources: list[str | None]) -> dict:
    segments = [{"action": "walk", "source": s, "story_span": None if s is None else [0, len(s)]} for s in sources]
    return {"name": name, "picks": picks, "plan": {"segments": segments}}


def test_close_and_shared_clip_frames_are_counted_on_the_shared_clock() -> None:
    a = _character("A", [_pick(0, 5, 0, 10), _pick(1, 6, 10, 10)], ["A walks", "both wave"])
    b = _character("B", [_pick(0, 5, 5, 10), _pick(1, 6, 15, 5), _pick(1, 7, 20, 5, hold=True)],
                   ["B walks", "both wave"])
    hips = {"A": np.array([[0.0, 0.0]] * 20), "B": np.array([[1.0, 0.0]] * 8 + [[0.3, 0.0]] * 4)}
    m = cast_frame_measures({"characters": [a, b]}, hips)
    # B ends at frame 12 and stands there, 0.3 m from A: frames 8..19 are close
    assert m["frames"] == 20 and m["close_frames"] == 12 and abs(m["min_hip_distance_m"] - 0.3) < 1e-9
    # clip 5 over frames 5..9 is shared; clip 6 over 15..19 is one clause's ("both wave")
    assert m["shared_clip_frames"] == 5


def test_a_crossing_cast_scores_each_character_and_keeps_hips_apart(real_pipeline, motion_db, tmp_path) -> None:
    floor = open_floor_scene()

    def plan(position, facing, target):
        scene = floor.model_copy(update={"start": floor.start.model_copy(update={"position": position,
                                                                                  "facing": facing})})
        return real_pipeline.stages.scheduler.plan_input(
            PlanInput(segments=[{"kind": "locomotion", "target": target}]), scene, real_pipeline.vocabulary())

    cast = CastPlan(scene="open-floor", duration_s=10.0, backend="rules", characters=[
        CastMember(name="Anna", plan=plan([-5.0, 0.0], 90.0, [5.0, 0.0])),
        CastMember(name="Ben", plan=plan([0.0, -5.0], 0.0, [0.0, 5.0]))])
    blend = "pmt" if "pmt" in real_pipeline.stages.blender._blender.models else "inertialization"
    request = GenerateRequest(story="they cross", seed=3, blend_method=blend)
    result, bvhs, _ = generate_cast_files(real_pipeline, request, cast, tmp_path, "cross")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cross.Anna.bvh", "cross.Ben.bvh", "cross.json"]
    feet = [n for n in motion_db.skeleton.joint_names if any(f in n.lower() for f in FOOT_NAMES)]
    scores = score_cast(result, bvhs, floor.model_dump(mode="json"), motion_db, feet,
                        foot_rest_heights(motion_db, feet))
    assert scores["close_frames"] == 0 and scores["shared_clip_frames"] == 0
    assert [r["name"] for r in scores["characters"]] == ["Anna", "Ben"]
    for row in scores["characters"]:
        assert row["obstacle_frames"] == 0 and row["trajectory_error_m"] < 0.2 and row["foot_skate"] < 0.5
    cost = cost_side_by_side(real_pipeline, request, cast)
    assert cost["characters"] == 2 and len(cost["alone_wall_s"]) == 2 and cost["cast_threads_wall_s"] > 0
    assert cost["cast_whole_regenerations_wall_s"] > 0
    assert 0 < cost["first_frame_streamed_s"] <= cost["stream_streamed_s"]
    assert 0 < cost["first_frame_whole_s"] <= cost["stream_whole_s"] and cost["stream_errors"] == []


def test_eval_characters_quick_scores_the_frames(real_pipeline, motion_db) -> None:
    """`storymotion eval characters --quick --frames`: the benchmark's first stories generated as
    the gateway generates them and scored at frame level (the frozen test split is not read here)."""
    from evaluation.cast_frames import FrameLevel
    from evaluation.characters import run_characters
    from evaluation.stages import EvalStages

    level = FrameLevel(EvalStages(db=motion_db, pipeline=real_pipeline), cost_stories=1)
    results = run_characters("validation", quick=True, frames_for=level.frames_for)
    fl = level.summary()
    assert fl["generated"] == fl["stories"] == results["stories"] > 0 and not fl["errors"]
    assert fl["close_frames"] == 0 and results["frames_below_min"] == 0
    assert fl["min_hip_distance_m"] >= 0.5 and fl["shared_clip_frames"] == 0 and fl["obstacle_frames"] == 0
    assert fl["arrival_to_planned_end_max_m"] < 0.5 and fl["drift_p95_m"] < 0.3
    # the first story's cost, and that of every story the checks regenerated (whole and as retakes)
    assert len(fl["cost"]) >= 1 and fl["cost"][0]["alone_sum_wall_s"] > 0
    assert all(c["regenerations"] for c in fl["cost"][1:])
