"""Training-data augmentation for the blender: mirrored takes and played faster or slower.

Both make motions the database does not hold but a user's story may ask for (a limp on the
other leg, a style walked at another tempo), which is what the unseen-style split measures.
A speed factor s plays the source at s times its rate: a window of T frames is read from
(T - 1) s + 1 source frames, root linearly and rotations by slerp; contacts from the nearest
frame. Root speeds change with s, as they would for a faster performance of the same steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motioncore.mirroring import CONTACTS_MIRRORED, mirror_motion, mirror_pairs, mirror_reference
from motioncore.rotations import quat_slerp
from motioncore.skeleton import Skeleton


@dataclass(frozen=True)
class Augmentation:
    mirror: float = 0.0  # probability that a window comes from the mirrored takes
    speed_min: float = 1.0  # speed factors drawn log-uniformly from [speed_min, speed_max]
    speed_max: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.mirror <= 1.0:
            raise ValueError(f"mirror must be a probability in [0, 1], got {self.mirror}")
        if not 0.25 <= self.speed_min <= self.speed_max <= 4.0:
            raise ValueError(
                f"speed range must satisfy 0.25 <= min <= max <= 4, got {self.speed_min}..{self.speed_max}"
            )

    @property
    def active(self) -> bool:
        return self.mirror > 0 or self.speed_min != 1.0 or self.speed_max != 1.0

    def speeds(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.speed_min == self.speed_max:
            return np.full(n, self.speed_min)
        return np.exp(rng.uniform(math.log(self.speed_min), math.log(self.speed_max), n))


def source_frames(nframes: int, speed: float) -> int:
    """Source frames a window of `nframes` reads at `speed`."""
    return int(math.ceil((nframes - 1) * speed - 1e-9)) + 1


def time_warped(
    rotations: np.ndarray, root: np.ndarray, contacts: np.ndarray, start: int, nframes: int, speed: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """nframes frames from `start` played at `speed`: (rot (T, J, 4), root (T, 3), contacts (T, 4)).
    The arrays must hold source_frames(nframes, speed) frames from start."""
    t = start + np.arange(nframes) * speed
    i0 = np.floor(t).astype(int)
    i1 = np.minimum(i0 + 1, len(root) - 1)
    w = t - i0
    rot = quat_slerp(rotations[i0], rotations[i1], np.broadcast_to(w[:, None], (nframes, rotations.shape[1])))
    pos = (1.0 - w)[:, None] * root[i0] + w[:, None] * root[i1]
    near = np.where(w < 0.5, i0, i1)
    return rot, pos, contacts[near]


def mirrored_frames(
    skeleton: Skeleton, rotations: np.ndarray, root: np.ndarray, contacts: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frames (rotations (N, J, 4), root (N, 3), contacts (N, 4)) mirrored left to right,
    with one reference pose for all of them (from every 30th frame's most upright one)."""
    pairs = mirror_pairs(skeleton.joint_names)
    reference = mirror_reference(skeleton, rotations[::30], root[::30])
    rot, pos = mirror_motion(skeleton, rotations, root, pairs, reference)
    return rot, pos, contacts[:, CONTACTS_MIRRORED]
