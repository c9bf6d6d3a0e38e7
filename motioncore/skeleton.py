"""Skeletons, motions and forward kinematics.

A `Skeleton` is a joint hierarchy with fixed rest offsets (metres, in the parent's frame);
joint 0 is the root and parents precede children. A `Motion` is a skeleton plus per-frame
local rotations (T, J, 4) and root positions (T, 3) at a frame rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.rotations import quat_conjugate, quat_mul, quat_normalize, quat_rotate, quat_to_matrix


@dataclass(frozen=True)
class Skeleton:
    joint_names: tuple[str, ...]  # (J,)
    parents: tuple[int, ...]  # (J,), -1 for the root; parents[j] < j
    offsets: np.ndarray  # (J, 3) metres, rest offset from the parent in the parent's frame
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)  # joint -> (3,) metres

    def __post_init__(self) -> None:
        njoints = len(self.joint_names)
        if len(self.parents) != njoints or np.shape(self.offsets) != (njoints, 3):
            raise ValueError(
                f"skeleton arrays disagree: {njoints} names, {len(self.parents)} parents, "
                f"offsets {np.shape(self.offsets)}"
            )
        if njoints == 0 or self.parents[0] != -1:
            raise ValueError("joint 0 must be the root (parent -1)")
        for j, p in enumerate(self.parents[1:], start=1):
            if not 0 <= p < j:
                raise ValueError(f"joint {j} ({self.joint_names[j]}) has parent {p}; parents must precede children")

    @property
    def njoints(self) -> int:
        return len(self.joint_names)

    def index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}; joints are {', '.join(self.joint_names)}") from None

    def find(self, *candidates: str) -> int | None:
        """Index of the first joint whose lower-cased name equals one of the candidates."""
        lowered = [n.lower() for n in self.joint_names]
        for c in candidates:
            if c.lower() in lowered:
                return lowered.index(c.lower())
        return None

    def to_dict(self) -> dict:
        return {
            "joint_names": list(self.joint_names),
            "parents": list(self.parents),
            "offsets_m": np.asarray(self.offsets, dtype=float).round(6).tolist(),
            "end_sites_m": {str(k): np.asarray(v, dtype=float).round(6).tolist() for k, v in self.end_sites.items()},
        }

    @staticmethod
    def from_dict(d: dict) -> Skeleton:
        return Skeleton(
            joint_names=tuple(d["joint_names"]),
            parents=tuple(int(p) for p in d["parents"]),
            offsets=np.asarray(d["offsets_m"], dtype=float),
            end_sites={int(k): np.asarray(v, dtype=float) for k, v in d.get("end_sites_m", {}).items()},
        )


@dataclass(frozen=True)
class Motion:
    skeleton: Skeleton
    rotations: np.ndarray  # (T, J, 4) local quaternions (w, x, y, z)
    root_positions: np.ndarray  # (T, 3) metres, world
    fps: float = CANONICAL_FPS

    def __post_init__(self) -> None:
        nframes = self.rotations.shape[0]
        if self.rotations.shape != (nframes, self.skeleton.njoints, 4):
            raise ValueError(f"rotations must be (T, {self.skeleton.njoints}, 4), got {self.rotations.shape}")
        if self.root_positions.shape != (nframes, 3):
            raise ValueError(f"root_positions must be ({nframes}, 3), got {self.root_positions.shape}")

    @property
    def nframes(self) -> int:
        return int(self.rotations.shape[0])


def _pose_arrays(
    skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """float64 views of a pose batch, checked: rotations (..., J, 4), root_positions (..., 3)."""
    rotations = np.asarray(rotations, dtype=np.float64)
    root_positions = np.asarray(root_positions, dtype=np.float64)
    if rotations.shape[-2:] != (skeleton.njoints, 4):
        raise ValueError(f"rotations must be (..., {skeleton.njoints}, 4), got {rotations.shape}")
    if root_positions.shape != rotations.shape[:-2] + (3,):
        raise ValueError(f"root_positions must be {rotations.shape[:-2] + (3,)}, got {root_positions.shape}")
    return rotations, root_positions


def forward_kinematics(
    skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions and global rotations.

    rotations: (..., J, 4) local quaternions; root_positions: (..., 3) metres.
    Returns (positions (..., J, 3) metres, global_rotations (..., J, 4)).
    """
    rotations, root_positions = _pose_arrays(skeleton, rotations, root_positions)
    rotations = quat_normalize(rotations)
    global_rot = np.empty_like(rotations)
    positions = np.empty(rotations.shape[:-1] + (3,))
    offsets = np.asarray(skeleton.offsets, dtype=np.float64)
    for j, p in enumerate(skeleton.parents):
        if p < 0:
            global_rot[..., j, :] = rotations[..., j, :]
            positions[..., j, :] = root_positions
        else:
            global_rot[..., j, :] = quat_mul(global_rot[..., p, :], rotations[..., j, :])
            positions[..., j, :] = positions[..., p, :] + quat_rotate(global_rot[..., p, :], offsets[j])
    return positions, global_rot


def joint_positions(
    skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray, joints: list[int] | None = None
) -> np.ndarray:
    """World positions (..., K, 3) of `joints` (default: all, K = J), metres.

    Same result as forward_kinematics(...)[0][..., joints, :] but with rotation matrices and
    only the ancestor chains of the requested joints (the feet need 5 of 21 joints): the hot
    path of contacts and metrics, several times faster than chaining quaternions.
    rotations: (..., J, 4) local quaternions; root_positions: (..., 3) metres.
    """
    rotations, root_positions = _pose_arrays(skeleton, rotations, root_positions)
    wanted = list(range(skeleton.njoints)) if joints is None else list(joints)
    needed: set[int] = set()
    for j in wanted:
        while j >= 0 and j not in needed:
            needed.add(j)
            j = skeleton.parents[j]
    order = sorted(needed)  # parents precede children
    mats = quat_to_matrix(rotations[..., order, :])  # (..., K, 3, 3)
    slot = {j: k for k, j in enumerate(order)}
    offsets = np.asarray(skeleton.offsets, dtype=np.float64)
    glob: dict[int, np.ndarray] = {}
    pos: dict[int, np.ndarray] = {}
    for j in order:
        p = skeleton.parents[j]
        local = mats[..., slot[j], :, :]
        if p < 0:
            glob[j], pos[j] = local, root_positions
        else:
            glob[j] = glob[p] @ local
            pos[j] = pos[p] + glob[p] @ offsets[j]
    return np.stack([pos[j] for j in wanted], axis=-2)


def motion_positions(motion: Motion) -> np.ndarray:
    """(T, J, 3) world joint positions of a motion, metres."""
    return joint_positions(motion.skeleton, motion.rotations, motion.root_positions)


def ancestors(skeleton: Skeleton, joint: int) -> list[int]:
    """joint and every joint above it up to the root, bottom first."""
    out = []
    while joint >= 0:
        out.append(joint)
        joint = skeleton.parents[joint]
    return out


def globals_to_locals(skeleton: Skeleton, glob: np.ndarray) -> np.ndarray:
    """Local rotations (..., J, 4) of global rotations (..., J, 4)."""
    local = np.array(glob, dtype=np.float64)
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            local[..., j, :] = quat_mul(quat_conjugate(glob[..., p, :]), glob[..., j, :])
    return quat_normalize(local)
