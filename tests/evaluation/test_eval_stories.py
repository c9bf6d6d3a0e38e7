"""The story benchmark through the real pipeline: the independent FK agrees with motioncore's
on the same result, and `storymotion eval stories --stories 2` prints its figures."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import REPO

KEYS = {
    "stories", "arrival_p95_m", "arrival_max_m", "drift_p95_m", "obstacle_frames", "trajectory_error_m",
    "foot_skate", "jerk_median", "jerk_p99", "jerk_p99_over_median", "source_jerk_median", "source_jerk_p99",
    "source_jerk_p99_over_median", "synthesized_share",
}  # fmt: skip


@pytest.fixture(scope="module")
def stages(motion_db):
    from evaluation.stages import load_stages

    return load_stages(db=motion_db)


def test_independent_fk_agrees_with_motioncore_on_a_generated_story(stages, tmp_path):
    from evaluation.bvh_scoring import bvh_world_positions, read_bvh_motion
    from evaluation.stages import default_blend_method
    from evaluation.stories import generate, load_scene, load_stories
    from motioncore.skeleton import Skeleton, forward_kinematics
    from proto.v1.gateway import GenerateRequest

    story = load_stories("validation", 1)[0]
    request = GenerateRequest(
        story=story.text, scene=load_scene(story.scene), seed=0, blend_method=default_blend_method(stages)
    )
    result, bvh_path = generate(stages.pipeline, request, tmp_path, story.id)
    ours = bvh_world_positions(read_bvh_motion(bvh_path))
    skeleton = Skeleton.from_dict(result["skeleton"])
    roots = np.array([f["root"] for f in result["frames"]])
    rotations = np.array([f["rotations"] for f in result["frames"]])
    theirs, _ = forward_kinematics(skeleton, rotations, roots)
    assert ours.shape == theirs.shape == (result["nframes"], skeleton.njoints, 3)
    assert np.abs(ours - theirs).max() < 1e-4
    assert (tmp_path / f"{story.id}.json").is_file()


def test_eval_stories_cli_prints_one_json_object_with_sane_figures(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "storymotion.cli", "eval", "stories", "--json", "--stories", "2"]
        + ["--rigs", "database,legs+20%", "--report", str(tmp_path / "report")],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1
    out = json.loads(lines[0])
    assert KEYS <= set(out) and out["split"] == "validation" and out["stories"] == 2 and out["failed"] == 0
    assert out["arrival_samples"] >= 4 and 0 <= out["arrival_p95_m"] <= out["arrival_max_m"] < 10
    assert 0 <= out["drift_p95_m"] < 10 and out["obstacle_frames"] >= 0 and 0 <= out["trajectory_error_m"] < 5
    assert 0 <= out["foot_skate"] <= 1 and 0 <= out["synthesized_share"] <= 1
    for key in ("jerk_median", "jerk_p99", "source_jerk_median", "source_jerk_p99"):
        assert math.isfinite(out[key]) and out[key] > 0
    assert out["jerk_p99"] >= out["jerk_median"] and out["source_jerk_p99"] >= out["source_jerk_median"]
    assert [(r["id"], r["rig"]) for r in out["per_story"]] == [
        ("apartment-01", "database"), ("apartment-06", "database"),
        ("apartment-01", "legs+20%"), ("apartment-06", "legs+20%")]
    assert set(out["by_rig"]) == {"database", "legs+20%"} and out["by_rig"]["legs+20%"]["failed"] == 0
    report = tmp_path / "report"
    assert (report / "stories-apartment.png").stat().st_size > 10_000
    assert "## Story benchmark" in (report / "stories.md").read_text()
    assert json.loads((report / "stories.json").read_text())["stories"] == 2


def test_eval_stories_refuses_an_unknown_rig_naming_the_option():
    proc = subprocess.run(
        [sys.executable, "-m", "storymotion.cli", "eval", "stories", "--json", "--rigs", "database,giant"],
        capture_output=True, text=True, cwd=REPO, timeout=120,
    )
    assert proc.returncode == 2 and "--rigs" in proc.stderr and "giant" in proc.stderr and proc.stdout == ""
