"""The paper's trajectory-following paths (Sec. 4.1): wave, circle, square over 20 s, as plans.

Each path is one locomotion segment with the text "walk", sampled at 30 fps as position-time
pairs (no scheduler involved):
    wave    x(t) = 2 sin(t), z(t) = t                       (metres, t in seconds)
    circle  one lap of a circle of 5 m diameter, from (0, 0), first heading +Z
    square  one lap of a square of 5 m side at constant speed (1 m/s), from (0, 0) up +Z
The facing target is the path's tangent. Every run starts from a pose drawn (seeded) from
the database frames that may start a pick, placed at the path's start facing its tangent.
Scored through the production pipeline by evaluation.trajectory.
"""

from __future__ import annotations

import math

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore import retiming as retime
from motioncore.character import direction_to_angle_deg, rotate_ground
from motioncore.metrics import foot_rest_heights
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import Pick, StartPose
from services.retrieval.domain.features import TRAJECTORY_COLUMNS

DURATION_S = 20.0
PATHS = ("wave", "circle", "square")


def path_points(name: str, duration_s: float = DURATION_S) -> np.ndarray:
    """(round(duration * 30) + 1, 2) ground points (x, z), metres, at 30 fps."""
    t = np.arange(int(round(duration_s * CANONICAL_FPS)) + 1) / CANONICAL_FPS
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


RUN_ABOVE_MPS = 1.6  # gait="speed": faster than the fastest walks in the database (95th percentile 1.5 m/s)


def path_plan(name: str, text: str = "walk", duration_s: float = DURATION_S, gait: str = "walk") -> Plan:
    """The path as a plan. gait="walk": one segment with `text`. gait="speed": split where
    the path's speed (1 s moving average) crosses RUN_ABOVE_MPS into "walk" / "run"
    segments, as a scheduler choosing the gait from the speed would."""
    points = path_points(name, duration_s)
    facing = tangent_facing(points)
    speed = np.linalg.norm(np.diff(points, axis=0), axis=1) * CANONICAL_FPS
    if gait == "walk":
        labels = np.array([text] * len(speed))
    elif gait == "speed":
        smooth = np.convolve(np.pad(speed, (15, 15), mode="edge"), np.ones(31) / 31, mode="valid")
        labels = np.where(smooth > RUN_ABOVE_MPS, "run", "walk")
    else:
        raise ValueError(f"unknown gait {gait!r}; choose walk or speed")
    cuts = [0] + [i for i in range(1, len(labels)) if labels[i] != labels[i - 1]] + [len(labels)]
    segments: list[Segment] = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        label = str(labels[a])
        segments.append(
            Segment(
                index=len(segments),
                text=label,
                kind="locomotion",
                action="run" if label == "run" else "walk",
                gait="run" if label == "run" else "walk",
                start_s=a / CANONICAL_FPS,
                end_s=b / CANONICAL_FPS,
                path=points[a : b + 1].tolist(),
                facing=facing[a : b + 1].tolist(),
                duration_source="path",
                speed_mps=float(speed[a:b].mean()),
            )
        )
    return Plan(
        scene=f"eval-{name}",
        fps=CANONICAL_FPS,
        duration_s=duration_s,
        backend="rules",
        start_position=points[0].tolist(),
        start_facing=float(facing[0]),
        segments=segments,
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
        if ref.frame_transforms is not None:
            per_frame = np.asarray(ref.frame_transforms, dtype=float)
            hips.append(rotate_ground(root, per_frame[:, 0]) + per_frame[:, 1:])
        else:
            hips.append(rotate_ground(root, ref.rotation_deg) + np.asarray(ref.translation_m))
        heights.append(np.asarray(db.positions[sl][:, feet, 1], dtype=float))
    return np.concatenate(hips), np.concatenate(heights)


def pose_jumps(matcher, picks: list[Pick]) -> list[float]:  # noqa: ANN001
    """Per pick boundary, the squared z-scored pose distance (lower + upper + learned groups,
    unit weights) between the frame that would have come next and the frame that did: 0 when
    a pick continues its predecessor's clip, larger for a harder transition."""
    db, z = matcher.db, matcher.normalised
    cols = np.setdiff1d(np.arange(z.shape[1]), TRAJECTORY_COLUMNS)
    out = []
    for prev, nxt in zip(picks, picks[1:], strict=False):
        after = db.clips[prev.clip.clip_id].start + prev.clip.stop
        first = db.clips[nxt.clip.clip_id].start + nxt.clip.start
        out.append(float(np.square(z[after, cols] - z[first, cols]).sum()))
    return out


def segment_bounds(picks: list[Pick], nsegments: int) -> list[tuple[int, int]]:
    """Per plan segment, the [first, stop) output frames its picks played (the generated timing)."""
    return retime.segment_bounds(
        [p.segment_index for p in picks], [p.output_start_frame for p in picks], [p.nframes for p in picks], nsegments
    )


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
