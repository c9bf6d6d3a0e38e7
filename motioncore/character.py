"""Character space: the root projected on the ground with its facing direction.

Motion matching compares poses and trajectories in this space so that a clip can be matched
wherever and whichever way it was captured. Ground vectors are (x, z) pairs; a facing angle is
degrees about +Y with 0 = +Z and 90 = +X, so direction = (sin a, cos a).
"""

from __future__ import annotations

from typing import overload

import numpy as np

UP = np.array([0.0, 1.0, 0.0])


def facing_directions(left_points: np.ndarray, right_points: np.ndarray) -> np.ndarray:
    """Unit ground facing vectors (T, 2) from left/right body points (T, K, 3) or (T, 3).

    A person facing +Z with Y up has their left side at +X, so forward = (left - right) x up.
    Averaging hips and shoulders (K = 2) makes the estimate robust to twisting.
    """
    across = np.asarray(left_points, dtype=float) - np.asarray(right_points, dtype=float)
    if across.ndim == 3:
        across = across.mean(axis=1)
    forward = np.cross(across, UP)
    ground = forward[..., [0, 2]]
    norm = np.linalg.norm(ground, axis=-1, keepdims=True)
    return ground / np.where(norm < 1e-9, 1.0, norm)


def direction_to_angle_deg(directions: np.ndarray) -> np.ndarray:
    """(..., 2) ground directions (x, z) -> (...) facing angles in degrees, (-180, 180]."""
    d = np.asarray(directions, dtype=float)
    return np.rad2deg(np.arctan2(d[..., 0], d[..., 1]))


def angle_to_direction(angle_deg: np.ndarray) -> np.ndarray:
    """(...) facing angles in degrees -> (..., 2) unit ground directions (x, z)."""
    a = np.deg2rad(np.asarray(angle_deg, dtype=float))
    return np.stack([np.sin(a), np.cos(a)], axis=-1)


def rotate_ground(vectors: np.ndarray, angle_deg: np.ndarray | float) -> np.ndarray:
    """Rotate ground vectors (..., 2) about +Y by angle_deg (broadcast over leading dims).

    Positive angles turn +Z towards +X, matching the facing convention.
    """
    v = np.asarray(vectors, dtype=float)
    a = np.deg2rad(np.asarray(angle_deg, dtype=float))[..., None]
    c, s = np.cos(a), np.sin(a)
    x, z = v[..., :1], v[..., 1:2]
    return np.concatenate([c * x + s * z, -s * x + c * z], axis=-1)


def to_character_space(points: np.ndarray, origin: np.ndarray, facing_deg: np.ndarray | float) -> np.ndarray:
    """Express ground points (..., 2) relative to a character at origin (..., 2) facing facing_deg.

    In character space the character stands at (0, 0) facing +Z.
    """
    return rotate_ground(np.asarray(points, dtype=float) - np.asarray(origin, dtype=float), -np.asarray(facing_deg))


def from_character_space(points: np.ndarray, origin: np.ndarray, facing_deg: np.ndarray | float) -> np.ndarray:
    """Inverse of `to_character_space`."""
    return rotate_ground(points, facing_deg) + np.asarray(origin, dtype=float)


@overload
def wrap_angle_deg(angle: float) -> float: ...
@overload
def wrap_angle_deg(angle: np.ndarray) -> np.ndarray: ...
def wrap_angle_deg(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap degrees into (-180, 180]: the one angle wrap. An array in, an array out; a float in,
    a float out, with the same bits (Python's % and numpy's mod round alike), for loops that
    wrap one angle per frame."""
    if isinstance(angle, float):
        return 180.0 - (180.0 - angle) % 360.0
    a = np.asarray(angle, dtype=float)
    return 180.0 - np.mod(180.0 - a, 360.0)


def apply_ground_transform(
    root_positions: np.ndarray,
    root_rotations: np.ndarray,
    rotation_deg: np.ndarray | float,
    translation_xz: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Place a clip on the ground: rotate about +Y by rotation_deg, then translate by (x, z).

    root_positions: (T, 3) metres; root_rotations: (T, 4) the root joint's local (= global)
    quaternions; rotation_deg: a float or (T,) per frame; translation_xz: (2,) or (T, 2) per
    frame. Returns new arrays (positions (T, 3), rotations (T, 4)); heights are kept.
    This is the 2D alignment a clip reference (proto.v1.ClipRef) carries.
    """
    from motioncore.rotations import quat_mul, yaw_quat

    pos = np.asarray(root_positions, dtype=float)
    angle = np.asarray(rotation_deg, dtype=float)
    ground = rotate_ground(pos[:, [0, 2]], angle) + np.asarray(translation_xz, dtype=float)
    out_pos = np.stack([ground[:, 0], pos[:, 1], ground[:, 1]], axis=-1)
    yaw = yaw_quat(angle)
    out_rot = quat_mul(yaw if yaw.ndim == 2 else yaw[None, :], np.asarray(root_rotations, dtype=float))
    return out_pos, out_rot


def ground_transform_between(
    from_position: np.ndarray, from_facing_deg: float, to_position: np.ndarray, to_facing_deg: float
) -> tuple[float, np.ndarray]:
    """The (rotation_deg, translation (2,)) that moves a character at from_position (x, z) facing
    from_facing_deg onto to_position facing to_facing_deg, for `apply_ground_transform`."""
    rotation = float(wrap_angle_deg(to_facing_deg - from_facing_deg))
    translation = np.asarray(to_position, dtype=float) - rotate_ground(np.asarray(from_position, dtype=float), rotation)
    return rotation, translation
