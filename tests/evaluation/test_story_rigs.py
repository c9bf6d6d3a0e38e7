"""A retargeted story keeps the scene: on synthetic rigs made from the database skeleton (legs
+20 %, legs -10 % with a root on the floor, an A-pose rest), the delivered character arrives
where the database skeleton does (the same arrival and drift figures), its feet stay planted
(foot skate measured on the delivered BVH), and the result's own metrics are the delivered
skeleton's. The hips' path is scaled about where the character stands, not the scene origin
(about the origin, legs +20 % miss their places by 0.45-0.90 m on these stories)."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.story_rigs import DATABASE, parse_rigs


@pytest.fixture(scope="module")
def scored(motion_db):
    """One validation story on the database skeleton and on every benchmark rig: results by rig."""
    from evaluation.stages import load_stages
    from evaluation.stories import load_stories, run_stories
    from evaluation.story_rigs import RIG_ROWS

    stages = load_stages(db=motion_db)
    results, _ = run_stories(load_stories("validation", 1), stages=stages, rigs=RIG_ROWS)
    return {r["rig"]: r for r in results["per_story"]}


def test_every_rig_arrives_where_the_database_skeleton_does(scored) -> None:
    base = scored[DATABASE]
    assert "error" not in base and base["arrivals"]
    for rig, row in scored.items():
        assert "error" not in row, (rig, row.get("error"))
        for a, b in zip(row["arrivals"], base["arrivals"], strict=True):
            assert a["place"] == b["place"] and abs(a["error_m"] - b["error_m"]) < 0.01, rig
        assert row["drift_p95_m"] == pytest.approx(base["drift_p95_m"], abs=0.01), rig
        assert row["trajectory_error_m"] == pytest.approx(base["trajectory_error_m"], abs=0.01), rig
        assert row["obstacle_frames"] == base["obstacle_frames"], rig


def test_retargeted_feet_stay_planted_on_the_delivered_skeleton(scored) -> None:
    base = scored[DATABASE]["foot_skate"]
    for rig, row in scored.items():
        # the benchmark's 5 cm over the planted height: the lifts scale with the legs (x0.9-1.2)
        assert row["foot_skate"] <= 1.15 * base, (rig, row["foot_skate"], base)


def test_the_results_metrics_are_the_delivered_skeletons(scored) -> None:
    for rig, row in scored.items():  # the pipeline's own trajectory error, on what it delivered
        assert row["reported_trajectory_error_m"] == pytest.approx(row["trajectory_error_m"], abs=0.005), rig


def test_rig_rows_are_named_or_refused() -> None:
    assert parse_rigs("all")[0] == DATABASE and parse_rigs(" legs+20% ,a-pose") == ("legs+20%", "a-pose")
    with pytest.raises(ValueError, match="giant"):
        parse_rigs("database,giant")
    with pytest.raises(ValueError, match="none given"):
        parse_rigs(",")


def test_the_metrics_follow_the_delivered_hips() -> None:
    """MetricsAccumulator measures on Delivered: a rig whose hips stand 0.5 m aside has that error."""
    from gateway.metrics import Delivered, MetricsAccumulator
    from proto.v1.frames import FrameChunk
    from tests.gateway.fakes import SCENE, SKELETON, FakeScheduler

    plan = FakeScheduler().plan("Walk.", SCENE)  # 2 s along +Z from the origin
    n = 60
    root = np.stack([np.zeros(n), np.full(n, 0.95), np.arange(n) / 30], axis=1)
    rot = np.tile([1.0, 0, 0, 0], (n, 5, 1))

    def aside(r: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return r, p + np.array([0.5, 0.0, 0.0])

    rest = np.array([0.1, 0.05, 0.1, 0.05])
    for delivered, want in ((None, 0.0), (Delivered(SKELETON, (1, 2, 3, 4), rest, 0, 0.0, aside), 0.5)):
        acc = MetricsAccumulator(SKELETON, (1, 2, 3, 4), plan, rest, nframes=n, delivered=delivered)
        acc.push(FrameChunk(0, 30.0, root, rot, np.zeros(n, np.int32)))
        assert acc.result().trajectory_error_m == pytest.approx(want, abs=1e-6)
        assert np.abs(acc.hip_xz()[:, 0] - want).max() < 1e-6
