"""Evaluation generates through the production pipeline: what it scores is what a client of
the gateway receives for the same request, and a start pose reaches retrieval."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gateway.encoders.messages import encode_json_result
from proto.v1.gateway import GenerateRequest

STORY = "A person walks for 2.5 seconds. Then the person waves the right hand happily for 2 seconds."


@pytest.fixture(scope="module")
def stages(motion_db):
    from evaluation.stages import load_stages

    return load_stages(db=motion_db)


@pytest.fixture(scope="module")
def scene():
    from evaluation.runner import COMPOSITION_SCENE
    from proto.v1.plan import Scene

    return Scene.model_validate_json(COMPOSITION_SCENE.read_text())


def test_the_evaluation_scores_the_frames_the_gateway_serves(stages, scene):
    from evaluation.render import render
    from evaluation.stages import default_blend_method
    from gateway.validation import check_request

    method = default_blend_method(stages)
    rendered = render(stages, story=STORY, scene=scene, seed=4, method=method)
    request = GenerateRequest(story=STORY, scene=scene, seed=4, blend_method=method, format="json")
    with stages.pipeline.start(request) as generation:
        served = json.loads(b"".join(encode_json_result(generation)))
    # planned by the gateway's own request check (its scheduler, gait speeds and vocabulary)
    assert rendered.planned == check_request(stages.pipeline, request).plan
    assert rendered.nframes == served["nframes"] == len(served["frames"])
    root = np.array([f["root"] for f in served["frames"]])
    rotations = np.array([f["rotations"] for f in served["frames"]])
    assert np.abs(rendered.root_positions - root).max() < 1e-5  # the JSON rounds to 1e-6
    assert np.abs(rendered.rotations - rotations).max() < 1e-5
    assert [p["clip"]["clip_id"] for p in served["picks"]] == [p.clip.clip_id for p in rendered.picks]
    assert rendered.done.synthesized_share == served["synthesized_share"]


def test_a_start_pose_reaches_retrieval_through_the_pipeline(stages):
    from evaluation.paper_paths import path_plan, start_poses
    from evaluation.render import render

    plan = path_plan("circle", duration_s=3.0)
    a, b = start_poses(stages.matcher, 2, seed=5)
    from_a, from_b = ([p.model_dump() for p in stages.matcher.match_plan(plan, seed=0, start=s)] for s in (a, b))
    assert from_a != from_b  # the two poses lead retrieval to other picks
    rendered = render(stages, plan=plan, seed=0, start=a, method="inertialization")
    assert [p.model_dump() for p in rendered.picks] == from_a
    assert rendered.planned == plan and rendered.nframes >= 60


def test_render_takes_a_story_or_a_plan(stages, scene):
    from evaluation.paper_paths import path_plan
    from evaluation.render import render

    with pytest.raises(ValueError, match="either"):
        render(stages, story=STORY, scene=scene, plan=path_plan("circle"), seed=0, method="pmt")
    with pytest.raises(ValueError, match="scene"):
        render(stages, story=STORY, seed=0, method="pmt")


def test_eval_trajectory_cli_keeps_its_keys():
    import subprocess
    import sys

    from tests.conftest import REPO

    proc = subprocess.run(
        [sys.executable, "-m", "storymotion.cli", "eval", "trajectory", "--starts", "1", "--json"],
        capture_output=True, text=True, cwd=REPO, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # the keys of the retrieval-only protocol it replaced, now measured on the pipeline's frames
    keys = {
        "trajectory_error_m", "physics_error_m", "floating_m", "penetration_m", "trajectory_error_p90_m",
        "max_deviation_m", "picks_per_run", "pose_jump", "junctions_per_run", "runs", "seconds",
    }  # fmt: skip
    assert set(out) == {"wave", "circle", "square"}
    for row in out.values():
        assert keys <= set(row) and row["runs"] == 1
        assert 0 <= row["trajectory_error_m"] <= row["max_deviation_m"] and row["picks_per_run"] >= 1
        assert 0 <= row["physics_error_m"] < 0.2


def test_the_paper_circle_is_followed_through_the_pipeline(stages):
    from evaluation.trajectory import evaluate_trajectory_following

    metrics, _ = evaluate_trajectory_following(stages, starts=3, seed=0, paths=("circle",))
    assert metrics["circle"]["runs"] == 3
    assert metrics["circle"]["trajectory_error_m"] < 0.15 and metrics["circle"]["physics_error_m"] < 0.02
