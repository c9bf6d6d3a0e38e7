"""Mirroring motion left to right: the reflection of the world across the plane x = 0.

Rigs do not share bone axes (Bandai's right limbs point their bones along -x where the left
ones use +x), so a joint's local rotation cannot simply move to its mirror joint. Mirroring
goes through the canonical T-pose of retargeting (`motioncore.canonical_pose`, made
from the take's most upright frame), where the body is left-right symmetric: a joint's world
rotation change from that pose, D = G T^-1, is reflected (M D M, M = diag(-1, 1, 1); for a
quaternion (w, x, y, z) -> (w, x, -y, -z)) and moved to its mirror joint:
    G'_j = M (G_m T_m^-1) M T_j            (m = the mirror joint of j)
so every bone points where the mirror of its partner's bone points, with the partner's twist
mirrored. Positions are exact up to how symmetric the reference pose is (`mirror_error_m`).
Quaternions (w, x, y, z); metres; Y up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motioncore.body import find_body
from motioncore.canonical_pose import canonical_pose, standing_frame
from motioncore.joint_names import joint_side, joint_stem
from motioncore.rotations import quat_conjugate, quat_mul
from motioncore.skeleton import Skeleton, forward_kinematics, globals_to_locals

# Foot contact channels (left ankle, left toe, right ankle, right toe) after mirroring.
CONTACTS_MIRRORED = np.array([2, 3, 0, 1])


def mirror_pairs(names: Sequence[str]) -> np.ndarray:
    """(J,) index of each joint's mirror: the joint of the other side with the same stem
    ('Foot_L' <-> 'Foot_R'), itself for a midline joint. A sided joint without a partner is an
    error naming it: mirroring would put its motion on the wrong side."""
    key = {(joint_side(n), joint_stem(n)): i for i, n in enumerate(names)}
    other = {"left": "right", "right": "left"}
    pairs = np.arange(len(names))
    for i, n in enumerate(names):
        side = joint_side(n)
        if side is None:
            continue
        j = key.get((other[side], joint_stem(n)))
        if j is None:
            raise ValueError(f"joint {n!r} has no {other[side]} partner to mirror to")
        pairs[i] = j
    return pairs


_REFLECT_X = np.array([1.0, 1.0, -1.0, -1.0])  # M R M for M = diag(-1, 1, 1), on quaternions


def mirror_positions(positions: np.ndarray) -> np.ndarray:
    """positions (..., 3) -> reflected across x = 0."""
    out = np.array(positions, dtype=np.float64)
    out[..., 0] = -out[..., 0]
    return out


def mirror_reference(skeleton: Skeleton, rotations: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Global rotations (J, 4) of the symmetric reference pose, from the most upright of the
    frames (rotations (F, J, 4) local, root (F, 3)); RetargetError for a rig without a humanoid body."""
    body = find_body(skeleton)
    positions, _ = forward_kinematics(skeleton, rotations, root)
    frame = standing_frame(body, positions)
    return canonical_pose(skeleton, body, rotations[frame], root[frame])


def mirror_motion(
    skeleton: Skeleton, rotations: np.ndarray, root: np.ndarray, pairs: np.ndarray, reference: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(rotations (..., J, 4) local, root (..., 3)) -> the mirrored motion, same shapes.
    pairs: mirror_pairs(skeleton.joint_names); reference: mirror_reference(...)."""
    _, glob = forward_kinematics(skeleton, rotations, root)
    change = quat_mul(glob[..., pairs, :], quat_conjugate(reference[pairs])) * _REFLECT_X
    return globals_to_locals(skeleton, quat_mul(change, reference)), mirror_positions(root)


def mirror_error_m(skeleton: Skeleton, rotations: np.ndarray, root: np.ndarray, mirrored: np.ndarray,
                   mirrored_root: np.ndarray, pairs: np.ndarray) -> float:
    """Largest distance (m) between a joint of the mirrored motion and the reflection of its
    partner in the original: 0 for an exactly symmetric reference pose."""
    positions, _ = forward_kinematics(skeleton, rotations, root)
    got, _ = forward_kinematics(skeleton, mirrored, mirrored_root)
    return float(np.linalg.norm(got - mirror_positions(positions[..., pairs, :]), axis=-1).max())
