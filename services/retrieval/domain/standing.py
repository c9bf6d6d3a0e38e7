"""A standing pose for standing segments ("stands still", "waits", "turns left in place").

A database without a standing take (the Bandai sets) has no caption to match "stand"; playing
the nearest caption ("raise the right hand") held in place is a substitute below the
similarity floor. Every take starts, though, from a person standing: the stillest frame of
the takes' first second (both feet on the ground, upright, lowest joint speed) is a real
standing pose from the mocap. It is found once per database (deterministic: the same
database gives the same frame) and held for the segment, turned about the vertical axis when
the segment's facing changes (a turn on the spot).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from motioncore.joint_roles import find_roles, role_indices
from motioncore.skeleton import forward_kinematics

SEARCH_FRAMES = 30  # the first second of each take, where its performer stands ready
WINDOW = 5  # frames either side over which the pose must be still
FOOT_LIFT_M = 0.05  # a foot within this of the take's lowest foot height is on the ground
UPRIGHT_COS = 0.95  # hips-to-head within about 18 degrees of vertical
STANDING_ACTIONS = frozenset({"stand"})
TURN_ACTIONS = frozenset({"walk-turn-left", "walk-turn-right"})


@dataclass(frozen=True)
class StandingPose:
    frame: int  # database frame (global index)
    clip_id: int
    local: int  # frame within its clip
    speed_mps: float  # mean joint speed around it, m/s


def standing_scores(positions: np.ndarray, fps: float, feet: list[int], hips: int, head: int) -> np.ndarray:
    """Stillness cost per frame (T,) of one take's joint positions (T, J, 3): the mean joint
    speed (m/s) over +-WINDOW frames; inf where a foot is lifted or the body is not upright.
    T >= 2."""
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=-1).mean(axis=1) * fps  # (T-1,)
    speed = np.concatenate([speed[:1], speed])  # (T,)
    kernel = np.ones(2 * WINDOW + 1) / (2 * WINDOW + 1)
    still = np.convolve(np.pad(speed, WINDOW, mode="edge"), kernel, mode="valid")
    foot_y = positions[:, feet, 1]  # (T, F); the take's own floor: its lowest height per joint
    planted = (foot_y - foot_y.min(axis=0) <= FOOT_LIFT_M).all(axis=1)  # each joint against its own lowest
    spine = positions[:, head] - positions[:, hips]
    upright = spine[:, 1] / np.maximum(np.linalg.norm(spine, axis=1), 1e-9) >= UPRIGHT_COS
    return np.where(planted & upright, still, np.inf)


def find_standing_pose(db) -> StandingPose:  # noqa: ANN001 - motiondb.MotionDatabase
    """The stillest upright, two-footed frame among the takes' first SEARCH_FRAMES frames
    (ties: the lowest frame index). ValueError if no take has one."""
    roles = find_roles(db.skeleton)
    feet = role_indices(roles, "left_ankle", "right_ankle", "left_toe", "right_toe")
    hips, head = int(roles["hips"] or 0), roles.get("head")
    if head is None:
        head = role_indices(roles, "left_thigh")[0]  # fallback never hit on the Bandai rig
    clips = [c for c in db.clips if min(SEARCH_FRAMES, c.nframes) >= 2 * WINDOW + 1]
    lengths = [min(SEARCH_FRAMES, c.nframes) for c in clips]
    rows = np.concatenate([np.arange(c.start, c.start + n) for c, n in zip(clips, lengths, strict=True)])
    rot = np.asarray(db.rotations[rows], dtype=np.float64)
    pos, _ = forward_kinematics(db.skeleton, rot, np.asarray(db.root_positions[rows], dtype=np.float64))
    best: tuple[float, int, int] | None = None
    at = 0
    for clip, n in zip(clips, lengths, strict=True):  # one forward-kinematics pass above, then per take
        cost = standing_scores(pos[at : at + n], db.fps, feet, hips, int(head))
        at += n
        cost[:WINDOW] = np.inf  # a window that runs off the take's start is not measured
        cost[n - WINDOW :] = np.inf
        k = int(np.argmin(cost))
        if np.isfinite(cost[k]) and (best is None or cost[k] < best[0]):
            best = (float(cost[k]), clip.id, k)
    if best is None:
        raise ValueError("no take of the database starts standing (both feet down, upright)")
    speed, clip_id, local = best
    return StandingPose(int(db.clips[clip_id].start + local), clip_id, local, speed)


_CACHE: dict[str, StandingPose] = {}
_LOCK = threading.Lock()


def standing_pose(db) -> StandingPose:  # noqa: ANN001 - motiondb.MotionDatabase
    """find_standing_pose, measured once per database version in this process."""
    with _LOCK:
        hit = _CACHE.get(db.version)
        if hit is None:
            hit = _CACHE[db.version] = find_standing_pose(db)
        return hit


def eased_yaw(start_deg: float, end_deg: float, n: int) -> np.ndarray:
    """(n,) facings from start_deg to end_deg (the short way; +-180 turns left), eased in
    and out (smoothstep) so the turn starts and stops gently; the last is end_deg."""
    delta = (end_deg - start_deg + 180.0) % 360.0 - 180.0
    if delta <= -179.999:
        delta = 180.0
    u = np.arange(1, n + 1) / max(n, 1)
    return start_deg + delta * (3 * u**2 - 2 * u**3)


__all__ = ["STANDING_ACTIONS", "TURN_ACTIONS", "StandingPose", "eased_yaw", "find_standing_pose",
           "standing_pose", "standing_scores"]
