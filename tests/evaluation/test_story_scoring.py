"""The story benchmark's scorer on synthetic motion with known answers (no database needed)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation.bvh_scoring import bvh_world_positions, quat_world_positions, read_bvh_motion
from evaluation.story_metrics import (
    foot_skate_ratio,
    frame_jerk,
    inside_polygon,
    jerk_summary,
    junction_stencils,
    obstacle_mask,
)
from evaluation.story_timeline import Span, action_drift, arrival_errors, retimed_plan_path, segment_spans

# Hips (root) -> Foot (0.1 m right, 0.9 m down) -> Toe (0.12 m forward, 0.05 m down), metres.
HIERARCHY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Foot
  {
    OFFSET 0.1 -0.9 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Toe
    {
      OFFSET 0 -0.05 0.12
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0.05
      }
    }
  }
}
MOTION
"""


def write_bvh(path, rows: np.ndarray, fps: float = 30.0):
    """A BVH of the hierarchy above; rows (T, 12): hip x y z, then ZXY degrees per joint."""
    lines = [HIERARCHY + f"Frames: {len(rows)}", f"Frame Time: {1.0 / fps:.9g}"]
    lines += [" ".join(f"{v:.9g}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def hip_rows(hip_xz: np.ndarray, height: float = 0.95) -> np.ndarray:
    rows = np.zeros((len(hip_xz), 12))
    rows[:, 0], rows[:, 1], rows[:, 2] = hip_xz[:, 0], height, hip_xz[:, 1]
    return rows


def test_fk_of_a_yawed_root_rotates_the_child_offsets(tmp_path):
    rows = hip_rows(np.array([[1.0, 2.0]]))
    rows[0, 5] = 90.0  # root Yrotation: +X turns to -Z
    motion = read_bvh_motion(write_bvh(tmp_path / "a.bvh", rows))
    assert motion.skeleton.names == ("Hips", "Foot", "Toe") and motion.skeleton.parents == (-1, 0, 1)
    assert motion.fps == pytest.approx(30.0)
    pos = bvh_world_positions(motion)
    # bvhio holds offsets in float32: exact to about 1e-8 m
    assert np.allclose(pos[0], [[1.0, 0.95, 2.0], [1.0, 0.05, 1.9], [1.12, 0.0, 1.9]], atol=1e-6)


def test_fk_applies_the_channels_in_file_order_intrinsically(tmp_path):
    rows = hip_rows(np.zeros((1, 2)))
    rows[0, 6:9] = [30.0, -20.0, 50.0]  # Foot: Z, X, Y degrees
    pos = bvh_world_positions(read_bvh_motion(write_bvh(tmp_path / "b.bvh", rows)))

    def axis(name: str, deg: float) -> np.ndarray:
        return Rotation.from_euler(name.lower(), deg, degrees=True).as_matrix()

    foot_rot = axis("Z", 30.0) @ axis("X", -20.0) @ axis("Y", 50.0)
    assert np.allclose(pos[0, 2] - pos[0, 1], foot_rot @ [0, -0.05, 0.12], atol=1e-6)


def test_quaternion_fk_matches_the_euler_fk(tmp_path):
    rng = np.random.default_rng(0)
    rows = hip_rows(rng.normal(size=(5, 2)))
    rows[:, 3:] = rng.uniform(-90, 90, size=(5, 9))
    motion = read_bvh_motion(write_bvh(tmp_path / "c.bvh", rows))
    quats = np.stack(
        [Rotation.from_euler("ZXY", rows[:, 3 + 3 * j : 6 + 3 * j], degrees=True).as_quat() for j in range(3)], axis=1
    )[..., [3, 0, 1, 2]]
    offsets = np.array([[0, 0, 0], [0.1, -0.9, 0], [0, -0.05, 0.12]])
    ours = quat_world_positions((-1, 0, 1), offsets, quats, rows[:, :3])
    assert np.allclose(ours, bvh_world_positions(motion), atol=1e-6)


def test_a_bvh_cut_short_is_read_as_the_frames_it_holds(tmp_path):
    path = write_bvh(tmp_path / "d.bvh", hip_rows(np.zeros((4, 2))))
    path.write_text(path.read_text().replace("Frames: 4", "Frames: 9"))
    assert read_bvh_motion(path).nframes == 4


def test_jerk_of_a_cubic_is_its_third_derivative():
    t = np.arange(40) / 30.0
    positions = np.zeros((40, 2, 3))
    positions[:, 0, 0] = t**3  # d3/dt3 = 6
    positions[:, 1, 1] = 2 * t**3  # 12
    jerk = frame_jerk(positions, 30.0)
    assert jerk.shape == (37,) and np.allclose(jerk, 9.0)
    spikes = np.full(100, 10.0)
    spikes[:2] = 1000.0
    s = jerk_summary(spikes)
    assert s["median"] == 10.0 and s["p99"] == pytest.approx(1000.0) and s["p99_over_median"] == pytest.approx(100.0)


def test_junctions_are_picks_that_do_not_play_on_and_their_stencils_are_around_them():
    from evaluation.stories import junction_frames

    def pick(clip_id: int, start: int, stop: int, at: int) -> dict:
        return {"clip": {"clip_id": clip_id, "start": start, "stop": stop}, "output_start_frame": at}

    # 0 -> 1: the same clip's next frames (no transition); 1 -> 2 another clip; 2 -> 3 a jump back
    picks = [pick(5, 0, 15, 0), pick(5, 15, 30, 15), pick(7, 40, 55, 30), pick(7, 10, 25, 45)]
    assert junction_frames(picks).tolist() == [30, 45]
    assert junction_frames(picks[:1]).tolist() == []
    mask = junction_stencils(np.array([30, 45]), 60)
    assert np.flatnonzero(mask).tolist() == list(range(22, 57))
    assert np.flatnonzero(junction_stencils(np.array([3]), 10)).tolist() == list(range(0, 10))


def test_foot_skate_counts_low_fast_foot_frames_only():
    n = 31
    x = np.arange(n) / 30.0  # 1 m/s along x
    planted_sliding = np.stack([x, np.full(n, 0.04), np.zeros(n)], axis=1)
    lifted_moving = np.stack([x, np.full(n, 0.2), np.zeros(n)], axis=1)
    planted_slow = np.stack([0.2 * x, np.full(n, 0.04), np.zeros(n)], axis=1)
    feet = np.stack([planted_sliding, lifted_moving, planted_slow], axis=1)  # (T, 3, 3)
    rest = np.array([0.02, 0.02, 0.02])
    assert foot_skate_ratio(feet[:, :1], rest[:1], 30.0) == pytest.approx(1.0)
    assert foot_skate_ratio(feet, rest, 30.0) == pytest.approx(1.0 / 3.0)
    # within 5 cm above *its own* rest height: a toe resting at 0.1 m is planted at 0.12 m
    assert foot_skate_ratio(lifted_moving[:, None] - [0, 0.08, 0], np.array([0.1]), 30.0) == pytest.approx(1.0)


def test_obstacles_are_grown_by_15_cm_circles_and_polygons_either_winding():
    square = [[0, 0], [2, 0], [2, 2], [0, 2]]
    obstacles = [{"kind": "circle", "center": [5, 0], "radius": 1.0}, {"kind": "polygon", "points": square[::-1]}]
    points = np.array(
        [[1, 1], [2.1, 1], [2.2, 1], [-0.1, -0.1], [-0.12, -0.12], [5, 1.1], [5, 1.2], [6.14, 0], [8, 8]], float
    )
    assert obstacle_mask(points, obstacles).tolist() == [True, True, False, True, False, True, False, True, False]
    concave = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]], float)  # an L
    assert inside_polygon(np.array([[0.5, 2.5], [2, 2], [2.5, 0.5]]), concave).tolist() == [True, False, True]


# A plan: walk from (0, 0) to place "a" at (3, 0) in 30 frames, then wave there for 30 frames.
SEGMENTS = [
    {
        "index": 0,
        "kind": "locomotion",
        "location": "a",
        "duration_source": "path",
        "start_s": 0.0,
        "end_s": 1.0,
        "path": np.stack([np.linspace(0, 3, 31), np.zeros(31)], axis=1).tolist(),
    },
    {"index": 1, "kind": "action", "location": "a", "start_s": 1.0, "end_s": 2.0, "path": [[3.0, 0.0]]},
]
SCENE = {
    "name": "test",
    "bounds": {"min": [-5, -5], "max": [10, 5]},
    "locations": [{"name": "a", "position": [3.0, 0.0]}],
    "obstacles": [{"kind": "circle", "center": [1.5, 0.0], "radius": 0.2}],
}


def test_segment_spans_come_from_the_timeline_or_else_the_plan():
    plan = {"fps": 30.0, "segments": SEGMENTS}
    spans, source = segment_spans({"nframes": 60, "plan": plan})
    assert source == "plan" and spans == [Span(0, 0, 30), Span(1, 30, 60)]
    timeline = [{"index": 0, "start_frame": 0, "stop_frame": 45}, {"index": 1, "start_frame": 45, "stop_frame": 75}]
    spans, source = segment_spans({"nframes": 70, "plan": plan, "timeline": timeline})
    assert source == "timeline" and spans == [Span(0, 0, 45), Span(1, 45, 70)]


def test_plan_is_stretched_onto_the_generated_frames():
    target = retimed_plan_path(SEGMENTS, [Span(0, 0, 60), Span(1, 60, 90)], 91)
    assert np.allclose(target[0], [0, 0]) and np.allclose(target[30], [1.5, 0]) and np.allclose(target[59], [2.95, 0])
    assert np.allclose(target[60:], [3, 0])
    same = retimed_plan_path(SEGMENTS, [Span(0, 0, 30), Span(1, 30, 60)], 60)
    assert np.allclose(same[:30, 0], np.arange(30) / 10.0)


def test_arrival_and_drift_on_a_late_hip():
    # the hip walks at 2/3 of the plan's speed: 2 m at the plan's end of the walk, then it
    # drifts from 2.0 to 2.5 m while the action plays
    hip = np.zeros((60, 2))
    hip[:31, 0] = np.linspace(0, 2, 31)
    hip[30:, 0] = np.linspace(2, 2.5, 30)
    spans = [Span(0, 0, 30), Span(1, 30, 60)]
    arrivals = arrival_errors(hip, SEGMENTS, spans, {"a": [3.0, 0.0]})
    assert len(arrivals) == 1 and arrivals[0]["frame"] == 30 and arrivals[0]["error_m"] == pytest.approx(1.0)
    drift = action_drift(hip, SEGMENTS, spans)
    assert drift.shape == (30,) and drift.max() == pytest.approx(1.0) and drift.min() == pytest.approx(0.5)
    # a walk that idles time away ("sits for ten seconds") is not an arrival
    fill = [SEGMENTS[0] | {"duration_source": "fill"}, SEGMENTS[1]]
    assert arrival_errors(hip, fill, spans, {"a": [3.0, 0.0]}) == []


def test_score_story_from_a_bvh(tmp_path):
    from evaluation.stories import SourceMeasures, score_story

    # the hip goes through the plan's walk exactly, then stands at the place
    hip = np.concatenate([np.stack([np.linspace(0, 3, 31), np.zeros(31)], 1), np.tile([[3.0, 0.0]], (29, 1))])
    motion = read_bvh_motion(write_bvh(tmp_path / "s.bvh", hip_rows(hip)))
    result = {"plan": {"scene": "test", "fps": 30.0, "segments": SEGMENTS}, "nframes": 60, "picks": []}
    source = SourceMeasures(np.full(10, 5.0), np.zeros((9, 2), bool))
    row, trace = score_story(result, motion, SCENE, np.array([0.05, 0.0]), source, "s")
    assert row["timeline_source"] == "plan" and row["arrival_max_m"] == pytest.approx(0.0, abs=1e-9)
    assert row["drift_p95_m"] == pytest.approx(0.0, abs=1e-9)
    assert row["trajectory_error_m"] == pytest.approx(0.0, abs=1e-9)
    # |x - 1.5| < 0.35 on the walk (0.1 m per frame): frames 12..18
    assert row["obstacle_frames"] == 7 and trace.obstacle_frames.sum() == 7
    # feet stay 0.9 / 0.95 m under a hip at 0.95 m: on the floor, sliding at 3 m/s while walking
    assert row["foot_skate"] == pytest.approx(30 / 59)
    assert row["jerk_median"] == pytest.approx(0.0, abs=1e-6) and row["source_jerk_median"] == 5.0
    assert row["synthesized_share"] == 0.0 and row["source_jerk_p99_over_median"] == pytest.approx(1.0)
