"""Standing segments hold a real standing pose from the mocap (no substitute caption), and a
turn on the spot reaches its facing: the whole pipeline in process, measured on
the output skeleton."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gateway.encoders import ENCODERS
from motioncore.character import direction_to_angle_deg, facing_directions
from motioncore.skeleton import forward_kinematics
from proto.v1.gateway import GenerateRequest
from services.retrieval.domain.standing import eased_yaw, find_standing_pose, standing_scores


def _run(pipeline, story: str) -> list[dict]:
    request = GenerateRequest(story=story, blend_method="inertialization")
    with pipeline.start(request) as generation:
        return [json.loads(line) for line in b"".join(ENCODERS["ndjson"](generation)).splitlines()]


def _motion(out: list[dict], db) -> tuple[np.ndarray, np.ndarray]:
    """Hip ground path (T, 2) and facing from the thighs (T,) degrees of the output frames."""
    frames = [f for m in out if m["type"] == "frames" for f in m["frames"]]
    rot = np.array([f["rotations"] for f in frames])
    root = np.array([f["root"] for f in frames])
    pos, _ = forward_kinematics(db.skeleton, rot, root)
    names = list(db.skeleton.joint_names)
    left, right = pos[:, names.index("UpperLeg_L")], pos[:, names.index("UpperLeg_R")]
    return root[:, [0, 2]], direction_to_angle_deg(facing_directions(left, right))


def _all_warnings(out: list[dict]) -> list[str]:
    found = list(out[0]["plan"].get("warnings", []))
    return found + [w for m in out if m["type"] == "pick" for w in m["pick"]["warnings"]]


def test_standing_still_holds_a_standing_pose_without_a_substitute(real_pipeline, motion_db) -> None:
    out = _run(real_pipeline, "a person stands still for 4 seconds")
    picks = [m["pick"] for m in out if m["type"] == "pick"]
    assert len(picks) == 1 and picks[0]["hold"] and picks[0]["clip"]["hold_frames"] == 120
    assert not any("nearest" in w or "no standing clip" in w for w in _all_warnings(out)), _all_warnings(out)
    hips, _ = _motion(out, motion_db)
    assert len(hips) == 120
    assert float(np.linalg.norm(hips - hips[0], axis=1).max()) < 0.2


@pytest.mark.parametrize(("story", "target"), [("a person turns left", 90.0), ("a person turns right", -90.0),
                                                ("a person turns around", 180.0)])
def test_a_turn_on_the_spot_reaches_its_facing(real_pipeline, motion_db, story: str, target: float) -> None:
    out = _run(real_pipeline, story)
    hips, facing = _motion(out, motion_db)
    start = float(facing[0])
    turned = float((facing[-1] - start + 180.0) % 360.0 - 180.0)
    error = abs((turned - target + 180.0) % 360.0 - 180.0)
    assert error <= 20.0, f"{story}: turned {turned:.0f} deg"
    assert float(np.linalg.norm(hips - hips[0], axis=1).max()) < 0.2
    assert all(m["pick"]["hold"] for m in out if m["type"] == "pick")


def test_the_standing_pose_is_still_planted_and_the_same_each_time(motion_db) -> None:
    pose = find_standing_pose(motion_db)
    assert pose == find_standing_pose(motion_db) and pose.speed_mps < 0.05
    assert motion_db.clips[pose.clip_id].start + pose.local == pose.frame


def test_standing_scores_reject_a_lifted_foot_and_a_moving_body() -> None:
    t = np.arange(20)
    pos = np.zeros((20, 4, 3))  # hips, head, left foot, right foot
    pos[:, 1, 1] = 0.7
    pos[:, 0, 1] = 0.0
    pos[:, :, 0] = np.where(t < 10, 0.0, 0.1 * (t - 10))[:, None]  # still, then moving
    pos[15:, 2, 1] = 0.2  # the left foot lifts
    cost = standing_scores(pos, 30.0, [2, 3], 0, 1)
    assert np.isinf(cost[15:]).all() and cost[2] < 1e-9 < cost[12]


def test_eased_yaw_ends_on_the_target_the_short_way() -> None:
    assert eased_yaw(0.0, 90.0, 30)[-1] == pytest.approx(90.0)
    assert eased_yaw(170.0, -170.0, 10)[-1] == pytest.approx(190.0)  # +20, not -340
    assert eased_yaw(0.0, 180.0, 4)[-1] == pytest.approx(180.0)
