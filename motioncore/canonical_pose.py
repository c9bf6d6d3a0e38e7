"""The canonical T-pose every rig is brought to, so that rest poses of any shape (T, A, ...)
and bone axes of any rig compare joint by joint (retargeting, mirroring).

The pose faces +Z, the hips, spine and neck point up (+Y), the arms straight out along +-X,
the legs straight down, each bone turned by the smallest rotation from where it was (so its
twist stays the rig's own); head, hands and clavicles keep their pose relative to their
parent, feet and toes their world orientation (flat on the floor). An A-pose rest and a T-pose
rest reach the same pose. Quaternions (w, x, y, z); metres; Y up.
"""

from __future__ import annotations

import numpy as np

from motioncore.body import Body
from motioncore.character import UP
from motioncore.rig import RetargetError, Rig
from motioncore.rotations import quat_conjugate, quat_mul, quat_normalize, quat_rotate, yaw_quat
from motioncore.skeleton import Skeleton, forward_kinematics, globals_to_locals


def _between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation (4,) turning direction a (3,) onto direction b (3,)."""
    a = a / max(np.linalg.norm(a), 1e-12)
    b = b / max(np.linalg.norm(b), 1e-12)
    d = float(np.dot(a, b))
    if d < -1.0 + 1e-10:  # opposite: half a turn about any perpendicular axis
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return np.concatenate([[0.0], axis / np.linalg.norm(axis)])
    return quat_normalize(np.concatenate([[1.0 + d], np.cross(a, b)]))


def _directions(body: Body) -> dict[int, tuple[int, np.ndarray]]:
    """joint -> (the joint its bone points to, the canonical direction of that bone)."""
    out: dict[int, tuple[int, np.ndarray]] = {}
    column = [body.hips, *body.spine, *body.neck] + ([body.head] if body.head is not None else [])
    for below, above in zip(column, column[1:], strict=False):
        out[below] = (above, UP)
    for arm, sign in zip(body.arms, (1.0, -1.0), strict=True):
        out[arm.upper] = (arm.lower, np.array([sign, 0.0, 0.0]))
        out[arm.lower] = (arm.end, np.array([sign, 0.0, 0.0]))
    for leg in body.legs:
        out[leg.upper] = (leg.lower, -UP)
        out[leg.lower] = (leg.end, -UP)
    return out


def facing_yaw_deg(body: Body, positions: np.ndarray) -> float:
    """Facing angle (degrees, 0 = +Z, 90 = +X) of a pose's positions (J, 3), from its hips and
    shoulders; RetargetError for a pose whose left-right axis is vertical (not upright)."""
    across = sum(positions[a.upper] - positions[b.upper] for a, b in (body.legs, body.arms))
    forward = np.cross(across, UP)
    if np.hypot(forward[0], forward[2]) < 0.2 * np.linalg.norm(across):
        raise RetargetError("the pose is not upright: its left-right axis (hips, shoulders) is vertical")
    return float(np.degrees(np.arctan2(forward[0], forward[2])))


def canonical_pose(skeleton: Skeleton, body: Body, rotations: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Global rotations (J, 4) of the canonical T-pose made from a pose (rotations (J, 4) local,
    root (3,)): facing +Z, column up, arms out, legs down; each bone turned by the smallest
    rotation (module docstring)."""
    positions, glob = forward_kinematics(skeleton, rotations, root)
    yaw = yaw_quat(np.asarray(-facing_yaw_deg(body, positions)))
    glob = quat_mul(yaw, glob)
    positions = quat_rotate(yaw, positions)
    directions = _directions(body)
    keep_world = {j for leg in body.legs for j in (leg.end, leg.tip) if j is not None}
    out = np.empty_like(glob)
    for j, p in enumerate(skeleton.parents):
        if j in keep_world or p < 0:
            out[j] = glob[j]
        else:  # keep the local rotation under the parent's new rotation
            out[j] = quat_mul(out[p], quat_mul(quat_conjugate(glob[p]), glob[j]))
        if j in directions:
            child, want = directions[j]
            bone_local = quat_rotate(quat_conjugate(glob[j]), positions[child] - positions[j])
            out[j] = quat_normalize(quat_mul(_between(quat_rotate(out[j], bone_local), want), out[j]))
    return out


def feet_on_floor_root(skeleton: Skeleton, body: Body, rotations: np.ndarray, floor_m: float = 0.0) -> np.ndarray:
    """Root position (3,) over the origin that puts the pose's lowest foot joint at floor_m."""
    positions, _ = forward_kinematics(skeleton, rotations, np.zeros(3))
    feet = [j for leg in body.legs for j in (leg.end, leg.tip) if j is not None]
    return np.array([0.0, floor_m - float(positions[feet, 1].min()), 0.0])


def standing_frame(body: Body, positions: np.ndarray) -> int:
    """Index of the most upright pose among world positions (N, J, 3): legs straight down, the
    spine up, arms hanging (the reference a database's T-pose is made from)."""
    positions = np.asarray(positions, dtype=np.float64)

    def off(a: int, b: int, want: np.ndarray) -> np.ndarray:
        d = positions[:, b] - positions[:, a]
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
        return np.arccos(np.clip(d @ want, -1.0, 1.0))

    chest = body.spine[-1] if body.spine else body.hips
    score = off(body.hips, chest, UP) if chest != body.hips else np.zeros(len(positions))
    for leg in body.legs:
        score = score + off(leg.upper, leg.lower, -UP) + off(leg.lower, leg.end, -UP)
    for arm in body.arms:
        score = score + 0.5 * (off(arm.upper, arm.lower, -UP) + off(arm.lower, arm.end, -UP))
    return int(np.argmin(score))


def tpose_rig(skeleton: Skeleton, body: Body, rotations: np.ndarray, root: np.ndarray, floor_m: float) -> Rig:
    """A Rig whose rest pose is the canonical T-pose made from a pose (rotations (J, 4), root (3,)),
    standing with its lowest foot joint at floor_m."""
    local = globals_to_locals(skeleton, canonical_pose(skeleton, body, rotations, root))
    return Rig(skeleton, local, feet_on_floor_root(skeleton, body, local, floor_m))
