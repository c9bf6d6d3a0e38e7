"""Steering and re-entry: an off-plan character comes back (dynamic target that converges).

Bandai's runs are straight takes, so aligning a run to the character's facing alone cannot
follow a curve, and once far off the plan every cost is large, so a relative tolerance would
let a clip play on forever. These tests pin both mechanisms (services/retrieval/config.yaml:
steer_max_deg, continue_max_drift_m) on the full database.
"""

from __future__ import annotations

import numpy as np
import pytest

from proto.v1.retrieval import StartPose
from services.retrieval.domain.evaluation import path_plan, render_picks


@pytest.fixture(scope="module")
def matcher(motion_db):
    from services.retrieval.domain import load_matcher
    from services.retrieval.settings import RetrievalSettings

    return load_matcher(motion_db, RetrievalSettings())


def run_error(matcher, name: str, text: str, steer: float, drift: float) -> float:  # noqa: ANN001
    cfg = matcher.config.matching
    saved = (cfg.steer_max_deg, cfg.continue_max_drift_m)
    cfg.steer_max_deg, cfg.continue_max_drift_m = steer, drift
    try:
        plan = path_plan(name, text=text, duration_s=20.0)
        picks = list(matcher.match_plan(plan, seed=0, start=StartPose(clip_id=1700, frame=40)))
    finally:
        cfg.steer_max_deg, cfg.continue_max_drift_m = saved
    hip, _ = render_picks(matcher.db, picks)
    return float(np.linalg.norm(hip - np.asarray(plan.segments[0].path)[:-1], axis=1).mean())


def test_running_a_circle_stays_near_it_only_with_steering_and_re_entry(matcher):
    free = run_error(matcher, "circle", "run", steer=0.0, drift=float("inf"))
    steered = run_error(matcher, "circle", "run", steer=30.0, drift=0.5)
    assert free > 5.0  # straight runs fly off the circle
    assert steered < 3.0 and steered < free / 3


def test_walking_paths_are_not_hurt_by_steering(matcher):
    for name in ("circle", "square"):
        assert run_error(matcher, name, "walk", steer=30.0, drift=0.5) < 0.15
