"""Layered motion ("waves while walking"): the upper body from one clip, the
rest from another, per joint, as game engines' layered blend per bone.

The mask is a weight per joint: 0 = the base (locomotion) clip's local rotation, 1 = the layer
(action) clip's. Joints at and below the hips (root position, hips, legs) keep weight 0, so the
feet keep the walk's contacts; the spine chain from the hips up to the chest ramps from 1/n to 1
(n = its joint count: 0.33 / 0.66 / 1 for three), so the torso turns over a few joints rather
than at one; everything above the chest (neck, head, clavicles, arms) takes 1. Local rotations
compose down the hierarchy, so the arms follow the action relative to the walking torso.
"""

from __future__ import annotations

import numpy as np

from motioncore.body import find_body
from motioncore.rotations import quat_normalize, quat_slerp
from motioncore.skeleton import Skeleton, ancestors


def upper_body_mask(skeleton: Skeleton) -> np.ndarray:
    """Per-joint layer weights (J,) in [0, 1] for a humanoid skeleton (RetargetError when the
    skeleton's hips, spine, arms and legs cannot be found by their roles)."""
    body = find_body(skeleton)
    weights = np.zeros(skeleton.njoints)
    spine = body.spine
    for k, j in enumerate(spine):
        weights[j] = (k + 1) / len(spine)
    chest = spine[-1] if spine else None
    for j in range(skeleton.njoints):
        if chest is not None and j != chest and chest in ancestors(skeleton, j):
            weights[j] = 1.0
    if chest is None:  # no spine between the hips and the arms: the arms' chains alone
        for arm in body.arms:
            for joint in (arm.root, arm.upper, arm.lower, arm.end):
                if joint is not None:
                    weights[joint] = 1.0
    return weights


def loop_indices(nframes: int, length: int, offset: int = 0) -> np.ndarray:
    """Frame indices (nframes,) into a clip of `length` frames, looped, starting at `offset`:
    how an action clip is stretched over a longer locomotion segment."""
    if length < 1:
        raise ValueError("a layer clip needs at least one frame")
    return (offset + np.arange(nframes)) % length


def layered_rotations(base: np.ndarray, layer: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Local rotations (T, J, 4) with each joint j slerped from `base` to `layer` by mask[j].

    base, layer: (T, J, 4) unit quaternions (the same convention); mask: (J,) in [0, 1].
    mask 0 returns base's rotation exactly (bitwise), mask 1 layer's exactly."""
    base = np.asarray(base, dtype=np.float64)
    layer = np.asarray(layer, dtype=np.float64)
    mask = np.asarray(mask, dtype=np.float64)
    if base.shape != layer.shape or base.ndim != 3 or base.shape[2] != 4:
        raise ValueError(f"base and layer must both be (T, J, 4), got {base.shape} and {layer.shape}")
    if mask.shape != (base.shape[1],) or np.any(mask < 0) or np.any(mask > 1):
        raise ValueError(f"mask must be ({base.shape[1]},) with weights in [0, 1], got shape {mask.shape}")
    out = base.copy()
    full = mask >= 1.0
    out[:, full] = layer[:, full]
    part = (mask > 0) & ~full
    if part.any():
        t = np.broadcast_to(mask[part], base[:, part].shape[:2])
        out[:, part] = quat_normalize(quat_slerp(base[:, part], layer[:, part], t))
    return out


__all__ = ["layered_rotations", "loop_indices", "upper_body_mask"]
