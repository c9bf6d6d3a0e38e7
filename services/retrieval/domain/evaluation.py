"""Trajectory following, the paper's protocol (Sec. 4.1): wave, circle, square over 20 s.

Each path is one locomotion segment with the text "walk", sampled at 30 fps as position-time
pairs (no scheduler involved):
    wave    x(t) = 2 sin(t), z(t) = t                       (metres, t in seconds)
    circle  one lap of a circle of 5 m diameter, from (0, 0), first heading +Z
    square  one lap of a square of 5 m side at constant speed (1 m/s), from (0, 0) up +Z
The facing target is the path's tangent. Every run starts from a pose drawn (seeded) from
the database frames that may start a pick, placed at the path's start facing its tangent.
Metrics (motioncore.metrics): trajectory error = mean ground distance target(t) vs hip(t);
physics error = foot floating + penetration of the lowest foot joint.
"""

from __future__ import annotations

import math
import time

import numpy as np

from motioncore.character import direction_to_angle_deg, rotate_ground
from motioncore.metrics import foot_rest_heights, physics_error, trajectory_error
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import Pick, StartPose

FPS = 30
DURATION_S = 20.0
PATHS = ("wave", "circle", "square")


def path_points(name: str, duration_s: float = DURATION_S) -> np.ndarray:
    """(round(duration * 30) + 1, 2) ground points (x, z), metres, at 30 fps."""
    t = np.arange(int(round(duration_s * FPS)) + 1) / FPS
    if name == "wave":
        return np.stack([2.0 * np.sin(t), t], axis=-1)
    if name == "circle":
        r, w = 2.5, 2 * math.pi / duration_s
        return np.stack([r - r * np.cos(w * t), r * np.sin(w * t)], axis=-1)
    if name == "square":
        side = 5.0
        s = (t / duration_s) * 4 * side  # arc length
        corners = np.array([[0, 0], [0, side], [side, side], [side, 0], [0, 0]], dtype=float)
        leg = np.minimum((s // side).astype(int), 3)
        frac = (s - leg * side) / side
        return corners[leg] + (corners[leg + 1] - corners[leg]) * frac[:, None]
    raise ValueError(f"unknown path {name!r}; choose from {', '.join(PATHS)}")


def tangent_facing(points: np.ndarray) -> np.ndarray:
    """(T,) facing angles, degrees, along a path (T, 2) (forward differences, last held)."""
    d = np.diff(points, axis=0)
    d = np.concatenate([d, d[-1:]], axis=0)
    return direction_to_angle_deg(d)


def path_plan(name: str, text: str = "walk", duration_s: float = DURATION_S) -> Plan:
    points = path_points(name, duration_s)
    facing = tangent_facing(points)
    segment = Segment(
        index=0,
        text=text,
        kind="locomotion",
        action="walk",
        gait="walk",
        start_s=0.0,
        end_s=duration_s,
        path=points.tolist(),
        facing=facing.tolist(),
        duration_source="path",
        speed_mps=float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum() / duration_s),
    )
    return Plan(
        scene=f"eval-{name}",
        fps=FPS,
        duration_s=duration_s,
        backend="rules",
        start_position=points[0].tolist(),
        start_facing=float(facing[0]),
        segments=[segment],
    )


def render_picks(db, picks: list[Pick]) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """(hip ground positions (T, 2), foot joint heights (T, 4)) of the picks, played in order."""
    feet = list(db.body_parts.feet)
    hips, heights = [], []
    for pick in picks:
        ref = pick.clip
        info = db.clips[ref.clip_id]
        sl = slice(info.start + ref.start, info.start + ref.stop)
        root = np.asarray(db.root_positions[sl], dtype=float)[:, [0, 2]]
        hips.append(rotate_ground(root, ref.rotation_deg) + np.asarray(ref.translation_m))
        heights.append(np.asarray(db.positions[sl][:, feet, 1], dtype=float))
    return np.concatenate(hips), np.concatenate(heights)


def rest_heights(db) -> np.ndarray:  # noqa: ANN001
    feet = list(db.body_parts.feet)
    return foot_rest_heights(np.asarray(db.positions[:, feet, 1]), np.asarray(db.contacts))


def start_poses(matcher, count: int, seed: int = 1234) -> list[StartPose]:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    frames = rng.choice(np.flatnonzero(matcher.allowed["locomotion"]), size=count, replace=False)
    clips = matcher.db.frame_clip[frames]
    return [
        StartPose(clip_id=int(c), frame=int(f - matcher.db.clips[c].start)) for c, f in zip(clips, frames, strict=True)
    ]


def evaluate_trajectories(matcher, *, starts: int = 50, paths: tuple[str, ...] = PATHS, text: str = "walk") -> dict:  # noqa: ANN001
    """{path: {"trajectory_error_m", "physics_error_m", ...}} averaged over `starts` runs."""
    db = matcher.db
    rest = rest_heights(db)
    poses = start_poses(matcher, starts)
    out: dict = {}
    for name in paths:
        plan = path_plan(name, text)
        target = path_points(name)[:-1]  # the target at every output frame t = f / 30
        traj, phys, floating, penetration, worst, picks_n = [], [], [], [], [], []
        t0 = time.perf_counter()
        for seed, pose in enumerate(poses):
            picks = list(matcher.match_plan(plan, seed=seed, start=pose))
            hip, heights = render_picks(db, picks)
            err = np.linalg.norm(hip - target, axis=1)
            traj.append(trajectory_error(target, hip))
            worst.append(float(err.max()))
            p = physics_error(heights, rest)
            phys.append(p["physics_error_m"])
            floating.append(p["floating_m"])
            penetration.append(p["penetration_m"])
            picks_n.append(len(picks))
        out[name] = {
            "trajectory_error_m": round(float(np.mean(traj)), 4),
            "physics_error_m": round(float(np.mean(phys)), 4),
            "floating_m": round(float(np.mean(floating)), 4),
            "penetration_m": round(float(np.mean(penetration)), 4),
            "trajectory_error_p90_m": round(float(np.percentile(traj, 90)), 4),
            "max_deviation_m": round(float(np.max(worst)), 4),
            "picks_per_run": round(float(np.mean(picks_n)), 1),
            "runs": len(poses),
            "seconds": round(time.perf_counter() - t0, 2),
        }
    return out
