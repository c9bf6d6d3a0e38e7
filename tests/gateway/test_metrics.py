"""Metrics: the fast feet FK equals the motion core's, S(t) equals the scheduler's."""

from __future__ import annotations

import numpy as np

from gateway.metrics import MetricsAccumulator, chain_positions, plan_positions
from motioncore.rotations import quat_normalize
from motioncore.skeleton import forward_kinematics
from proto.v1.frames import FrameChunk
from tests.gateway.fakes import SCENE, SKELETON, FakeScheduler


def test_chain_positions_match_forward_kinematics() -> None:
    rng = np.random.default_rng(3)
    rot = quat_normalize(rng.normal(size=(40, 5, 4)))
    root = rng.normal(size=(40, 3))
    expected = forward_kinematics(SKELETON, rot, root)[0][:, [2, 4, 1]]
    np.testing.assert_allclose(chain_positions(SKELETON, rot, root, [2, 4, 1]), expected, atol=1e-9)


def test_plan_positions_follow_the_segments() -> None:
    plan = FakeScheduler().plan("Walk. Walk.", SCENE)
    xz = plan_positions(plan, np.array([0.0, 1.0, 2.5, 4.0, 9.0]))
    np.testing.assert_allclose(xz, [[0, 0], [0, 1], [0, 2.5], [0, 4], [0, 4]], atol=1e-9)


def test_a_motion_off_the_plan_has_that_trajectory_error() -> None:
    plan = FakeScheduler().plan("Walk.", SCENE)  # 2 s along +Z from the origin
    acc = MetricsAccumulator(SKELETON, (1, 2, 3, 4), plan, np.array([0.1, 0.05, 0.1, 0.05]), nframes=60)
    n = 60
    root = np.stack([np.full(n, 0.5), np.full(n, 0.95), np.arange(n) / 30], axis=1)  # 0.5 m to the side
    rot = np.tile([1.0, 0, 0, 0], (n, 5, 1))
    acc.push(FrameChunk(0, 30.0, root[:25], rot[:25], np.zeros(25, np.int32)))
    acc.push(FrameChunk(25, 30.0, root[25:], rot[25:], np.zeros(35, np.int32)))
    m = acc.result()
    assert abs(m.trajectory_error_m - 0.5) < 1e-6
    assert m.physics_error_m >= 0 and m.foot_sliding_mps >= 0


def test_plan_positions_equal_the_schedulers_s_of_t_on_the_example_story() -> None:
    import json
    from pathlib import Path

    from proto.v1.plan import Scene
    from services.scheduler.domain import Scheduler
    from services.scheduler.domain.sampling import plan_position_at

    root = Path(__file__).resolve().parents[2] / "examples"
    scene = Scene.model_validate(json.loads((root / "scenes" / "park.json").read_text()))
    plan = Scheduler().plan((root / "stories" / "park.txt").read_text(), scene, "rules")
    times = np.linspace(0, plan.duration_s, 997)
    expected = [[(s := plan_position_at(plan, t)).x, s.z] for t in times]
    np.testing.assert_allclose(plan_positions(plan, times), expected, atol=1e-9)
