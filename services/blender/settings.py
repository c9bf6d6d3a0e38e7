"""Settings of the blender service (environment: STORYMOTION_*)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from motiondb.settings import REPO_ROOT
from runtime.settings import StoryMotionSettings

CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"


class BlenderSettings(StoryMotionSettings):

    # The motion database the clip references point into (same variable as the db build).
    db_dir: Path = REPO_ROOT / ".cache" / "storymotion" / "db"
    # Folder of the trained checkpoints: pmt.pt, pmt_no_pg.pt, pmt_no_pg_no_dam.pt.
    blender_checkpoint_dir: Path = CHECKPOINT_DIR
    # Load the model at start-up; False serves the classical baselines only.
    blender_load_model: bool = True
    # What runs the learned models: "onnx" (their ONNX export, run by onnxruntime: no torch
    # import, the first start of a checkpoint exports it into blender_onnx_cache_dir) or "torch".
    blender_runtime: Literal["onnx", "torch"] = "onnx"
    blender_onnx_cache_dir: Path = REPO_ROOT / ".cache" / "storymotion" / "blender-onnx"
    # Intra-op threads of the runtime (0 = its own default). 1 is the fastest on a shared,
    # loaded 2-core machine: with 2, each op waits for the slower thread.
    blender_threads: int = 1
    # Longest transition accepted, frames (30 fps); the model is evaluated up to 70.
    blender_max_transition_frames: int = 70
    # Method and transition length used when a request names none.
    blender_default_method: str = "pmt"
    blender_default_transition_frames: int = 10
    # Frames of a transition from a clip that stays in place into a new segment whose clip
    # moves (a bow into a walk, a wave into a run), at least the request's length: 10 frames
    # there were the jerkiest of the wide validation stories (bench/RESULTS.md). Into an action
    # at its place, or from a walk into a walk, the request's length. 0: the request's everywhere.
    blender_boundary_transition_frames: int = 14
    # Progressive-generation iterations r of the pmt method.
    blender_iterations: int = 3
    # Lock planted feet with two-bone leg IK after everything that moves the root
    # (services/blender/domain/foot_lock.py); the stream then holds back up to 15 frames.
    blender_foot_lock: bool = True
    # HTTP server; another address than loopback needs STORYMOTION_SERVICE_TOKEN (runtime/service_auth.py).
    blender_host: str = "127.0.0.1"
    blender_port: int = 8003
