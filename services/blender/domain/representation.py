"""The frame representation of the Progressive Mask Transformer (paper Appendix A).

One frame is x_t = {r_t, p_t, c_t, m_t}, D = J * 6 + 8, laid out as

    offset 0        r_t  (J * 6)  local rotation of every joint, 6D (first two columns of
                                  the rotation matrix, column 0 then column 1; motioncore)
    offset J*6      p_t  (3)      root (hip) position, metres, in the window's canonical frame
    offset J*6+3    c_t  (4)      foot contacts (left ankle, left toe, right ankle, right toe), 0/1
    offset J*6+7    m_t  (1)      mask flag: 1 = the frame is missing (still masked), 0 = known

Canonical frame of a window: the root of the last context frame stands at the ground origin
(x = z = 0, height kept) facing +Z. Moving a window to it removes the world placement so the
network sees every transition the same way; `from_canonical` puts the result back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motioncore.rotations import quat_mul, quat_rotate, quat_to_6d, sixd_to_quat, yaw_quat

NCONTACTS = 4
CONTEXT_FRAMES = 10  # past frames the model sees before a transition
TARGET_FRAMES = 2  # frames of the next clip the model sees after a transition


@dataclass(frozen=True)
class Layout:
    """Offsets of the parts of x_t for a skeleton of `njoints` joints."""

    njoints: int

    @property
    def rot(self) -> slice:
        return slice(0, self.njoints * 6)

    @property
    def root(self) -> slice:
        return slice(self.njoints * 6, self.njoints * 6 + 3)

    @property
    def contacts(self) -> slice:
        return slice(self.njoints * 6 + 3, self.njoints * 6 + 3 + NCONTACTS)

    @property
    def mask(self) -> int:
        return self.njoints * 6 + 3 + NCONTACTS

    @property
    def size(self) -> int:
        return self.njoints * 6 + 8


def layout_for(njoints: int) -> Layout:
    layout = Layout(njoints)
    assert layout.size == njoints * 6 + 3 + NCONTACTS + 1  # the paper's D = J x 6 + 8
    return layout


def root_yaw_deg(root_rotation: np.ndarray) -> np.ndarray:
    """Facing (degrees, 0 = +Z, 90 = +X) of root rotations (..., 4): the yaw of the root's +Z axis.

    Any fixed yaw reference is fine for canonicalisation as long as it is the same for the
    forward and the inverse transform; the root's own +Z axis projected on the ground is one.
    """
    forward = quat_rotate(root_rotation, np.array([0.0, 0.0, 1.0]))
    return np.degrees(np.arctan2(forward[..., 0], forward[..., 2]))


def canonical_transform(root_rotation: np.ndarray, root_position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(yaw_deg (...), origin (..., 3)) of the canonical frame anchored at one frame's root.

    root_rotation: (..., 4); root_position: (..., 3). The origin keeps height 0 (only the
    ground position moves), so heights stay absolute and the floor stays at y = 0.
    """
    origin = np.array(root_position, dtype=np.float64)
    origin[..., 1] = 0.0
    return root_yaw_deg(np.asarray(root_rotation, dtype=np.float64)), origin


def to_canonical(
    rotations: np.ndarray, root_positions: np.ndarray, yaw_deg: np.ndarray | float, origin: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate by -yaw about +Y around `origin`, which moves to 0.

    rotations (..., T, J, 4); root_positions (..., T, 3); yaw_deg (...); origin (..., 3).
    Returns new arrays of the same shapes (only the root joint's rotation changes).
    """
    inv = yaw_quat(-np.asarray(yaw_deg, dtype=np.float64))[..., None, :]  # (..., 1, 4)
    rotations = np.array(rotations, dtype=np.float64)
    rotations[..., 0, :] = quat_mul(inv, rotations[..., 0, :])
    offset = np.asarray(root_positions, dtype=np.float64) - np.asarray(origin, dtype=np.float64)[..., None, :]
    positions = quat_rotate(inv, offset)
    return rotations, positions


def from_canonical(
    rotations: np.ndarray, root_positions: np.ndarray, yaw_deg: np.ndarray | float, origin: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of `to_canonical` (same shapes)."""
    fwd = yaw_quat(np.asarray(yaw_deg, dtype=np.float64))[..., None, :]
    rotations = np.array(rotations, dtype=np.float64)
    rotations[..., 0, :] = quat_mul(fwd, rotations[..., 0, :])
    positions = quat_rotate(fwd, np.asarray(root_positions, dtype=np.float64))
    positions = positions + np.asarray(origin, dtype=np.float64)[..., None, :]
    return rotations, positions


def encode_frames(
    rotations: np.ndarray,
    root_positions: np.ndarray,
    contacts: np.ndarray | None = None,
    masked: np.ndarray | None = None,
) -> np.ndarray:
    """Frames -> x (..., T, D) float32. rotations (..., T, J, 4) local quats; root_positions
    (..., T, 3) metres; contacts (..., T, 4) 0/1 (zeros when unknown); masked (..., T) bool
    (False when not given). Leading axes (a batch of windows) are optional."""
    rotations = np.asarray(rotations)
    if rotations.ndim < 3 or rotations.shape[-1] != 4 or np.shape(root_positions) != (*rotations.shape[:-2], 3):
        raise ValueError(
            f"need rotations (T, J, 4) and root_positions (T, 3), got {rotations.shape}, {np.shape(root_positions)}"
        )
    frames, njoints = rotations.shape[:-2], rotations.shape[-2]
    layout = layout_for(njoints)
    x = np.zeros((*frames, layout.size), dtype=np.float32)
    x[..., layout.rot] = quat_to_6d(rotations).reshape(*frames, njoints * 6)
    x[..., layout.root] = root_positions
    if contacts is not None:
        x[..., layout.contacts] = contacts
    if masked is not None:
        x[..., layout.mask] = np.asarray(masked, dtype=np.float32)
    return x


def decode_frames(x: np.ndarray, njoints: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (..., T, D) -> (rotations (..., T, J, 4) unit quats, root_positions (..., T, 3),
    contacts (..., T, 4) in [0, 1])."""
    layout = layout_for(njoints)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim < 2 or x.shape[-1] != layout.size:
        raise ValueError(f"x must be (T, {layout.size}) for {njoints} joints, got {x.shape}")
    rotations = sixd_to_quat(x[..., layout.rot].reshape(*x.shape[:-1], njoints, 6))
    return rotations, x[..., layout.root].copy(), x[..., layout.contacts].copy()
