"""The path follower on the full database: an off-path gait is brought onto its path.

Bandai's runs are straight takes, so a run can follow a circle only if something turns it:
the yaw adjustment of the path follower (services/retrieval/config.yaml `follow`) and the
steering of newly entered clips. With the follower's corrections switched off (half-lives
so long nothing moves, no clamp), straight runs fly off the circle.
"""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.paper_paths import path_plan, render_picks
from proto.v1.retrieval import StartPose


@pytest.fixture(scope="module")
def matcher(motion_db):
    from services.retrieval.domain import load_matcher
    from services.retrieval.settings import RetrievalSettings

    return load_matcher(motion_db, RetrievalSettings())


def distance_to_path(matcher, name: str, text: str, duration_s: float, follow: dict | None = None) -> np.ndarray:
    cfg = matcher.config
    saved = cfg.follow
    if follow is not None:
        cfg.follow = cfg.follow.model_copy(update=follow)
    try:
        plan = path_plan(name, text=text, duration_s=duration_s)
        picks = list(matcher.match_plan(plan, seed=0, start=StartPose(clip_id=1700, frame=40)))
    finally:
        cfg.follow = saved
    hip, _ = render_picks(matcher.db, picks)
    path = np.asarray(plan.segments[0].path)
    return np.min(np.linalg.norm(hip[:, None, :] - path[None, :, :], axis=-1), axis=1)


def test_running_a_circle_stays_on_it_only_with_the_follower(matcher):
    off = {"position_half_life_s": 1e6, "rotation_half_life_s": 1e6, "max_distance_m": 1e6}
    free = distance_to_path(matcher, "circle", "run", 8.0, follow=off)
    followed = distance_to_path(matcher, "circle", "run", 8.0)
    assert free.max() > 1.0  # straight runs leave the circle
    assert followed.max() <= matcher.config.follow.max_distance_m + 0.05


def test_walking_paths_stay_in_their_corridor(matcher):
    for name in ("circle", "square"):
        assert distance_to_path(matcher, name, "walk", 14.0).max() <= matcher.config.follow.max_distance_m + 0.05
