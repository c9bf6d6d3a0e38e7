"""Fixtures for the blender tests: a small synthetic database and a tiny random model.

The synthetic database uses the real skeleton's hierarchy (the Bandai 21-joint rig) with
smooth, deterministic motion, so the tests run in seconds without the built database.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts
from motioncore.rotations import axis_angle_to_quat, quat_mul, yaw_quat
from motioncore.skeleton import Skeleton, forward_kinematics
from motiondb.database import MotionDatabase
from services.blender.domain.model import PMTConfig, PMTModel
from services.blender.settings import BlenderSettings

NAMES = (
    "Hips",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "Shoulder_L",
    "UpperArm_L",
    "LowerArm_L",
    "Hand_L",
    "Shoulder_R",
    "UpperArm_R",
    "LowerArm_R",
    "Hand_R",
    "UpperLeg_L",
    "LowerLeg_L",
    "Foot_L",
    "Toes_L",
    "UpperLeg_R",
    "LowerLeg_R",
    "Foot_R",
    "Toes_R",
)
PARENTS = (-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
OFFSETS = [
    [0, 0, 0],
    [0.157, 0, 0],
    [0.09, -0.004, 0],
    [0.164, 0, 0],
    [0.065, 0, 0],
    [0.13, -0.002, 0.05],
    [0.053, 0, 0],
    [0.243, 0, 0],
    [0.223, 0, 0],
    [0.13, -0.002, -0.05],
    [-0.053, 0, 0],
    [-0.243, 0, 0],
    [-0.223, 0, 0],
    [-0.022, -0.065, 0],
    [0.391, 0, 0],
    [0.41, 0, 0],
    [0.118, 0, 0],
    [-0.022, 0.065, 0],
    [-0.391, 0, 0],
    [-0.41, 0, 0],
    [-0.118, 0, 0],
]


def synthetic_skeleton(offsets=OFFSETS) -> Skeleton:
    return Skeleton(NAMES, PARENTS, np.asarray(offsets, dtype=float))


def synthetic_clip(nframes: int, seed: int, speed: float = 1.0, turn_deg_s: float = 0.0):
    """(rotations (T, J, 4), root (T, 3)): a smooth sway of every joint while the root travels."""
    rng = np.random.default_rng(seed)
    t = np.arange(nframes) / 30.0
    amp = rng.uniform(0.05, 0.4, size=(21, 3))
    freq = rng.uniform(0.5, 2.0, size=(21, 1))
    phase = rng.uniform(0, 2 * np.pi, size=(21, 3))
    aa = amp[None] * np.sin(2 * np.pi * freq[None] * t[:, None, None] + phase[None])  # (T, J, 3)
    rot = axis_angle_to_quat(aa)
    yaw = rng.uniform(-180, 180) + turn_deg_s * t
    upright = axis_angle_to_quat(np.array([0.0, 0.0, np.pi / 2]))  # the rig's +X (spine) up
    rot[:, 0] = quat_mul(yaw_quat(yaw), quat_mul(upright[None], rot[:, 0]))
    heading = np.stack([np.sin(np.radians(yaw)), np.zeros_like(t), np.cos(np.radians(yaw))], -1)
    root = np.cumsum(heading * speed / 30.0, axis=0) + np.array([rng.uniform(-2, 2), 0.9, rng.uniform(-2, 2)])
    return rot, root


def make_db(tmp_path, offsets=OFFSETS, nclips: int = 6, nframes: int = 90) -> MotionDatabase:
    skeleton = synthetic_skeleton(offsets)
    rots, roots, clips, start = [], [], [], 0
    for i in range(nclips):
        rot, root = synthetic_clip(nframes + 10 * i, seed=i, speed=0.5 + 0.3 * i, turn_deg_s=10.0 * i)
        rots.append(rot)
        roots.append(root)
        clips.append(
            {
                "id": i,
                "name": f"synthetic/clip_{i:03d}.bvh",
                "dataset": "synthetic",
                "content": "walk",
                "style": None,
                "captions": ["walk"],
                "start": start,
                "nframes": len(rot),
            }
        )
        start += len(rot)
    rotations = np.concatenate(rots).astype(np.float32)
    root_positions = np.concatenate(roots).astype(np.float32)
    positions = forward_kinematics(skeleton, rotations, root_positions)[0]
    feet = positions[:, [15, 16, 19, 20]]
    contacts = foot_contacts(feet, 30.0, np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2))
    meta = {"format": 1, "version": "synthetic-v1", "fps": 30.0, "skeleton": skeleton.to_dict(), "clips": clips}
    arrays = {
        "rotations": rotations,
        "root_positions": root_positions,
        "positions": positions.astype(np.float32),
        "contacts": contacts.astype(np.float32),
    }
    return MotionDatabase(tmp_path, meta, arrays)


def tiny_model(mode: str = "pmt", seed: int = 0, perturb: bool = True) -> PMTModel:
    """A small random PMT; with perturb the output head is non-zero (not the identity)."""
    torch.manual_seed(seed)
    model = PMTModel(PMTConfig(njoints=21, d_model=32, nlayers=2, nheads=2, d_ff=64, keyframe_hidden=32, mode=mode))
    if perturb:
        with torch.no_grad():
            model.head.weight.normal_(0, 0.01)
    return model.eval()


@pytest.fixture()
def synth_db(tmp_path) -> MotionDatabase:
    return make_db(tmp_path)


@pytest.fixture()
def settings(tmp_path) -> BlenderSettings:
    return BlenderSettings(blender_checkpoint_dir=tmp_path / "ckpt", blender_onnx_cache_dir=tmp_path / "onnx",
                           blender_threads=1)
