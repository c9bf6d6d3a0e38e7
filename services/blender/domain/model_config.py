"""The PMT network's configuration and mask modes, and the interface every runtime of it offers.

Kept apart from `model` (torch) so that serving, which runs the exported network
(`onnx_runtime`), never imports torch: its import alone is most of a CLI start.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np

from services.blender.domain.representation import CONTEXT_FRAMES, TARGET_FRAMES


class MaskMode(StrEnum):
    pmt = "pmt"
    no_pg = "no_pg"
    no_pg_no_dam = "no_pg_no_dam"


@dataclass(frozen=True)
class PMTConfig:
    njoints: int
    d_model: int = 128
    nlayers: int = 3
    nheads: int = 4
    d_ff: int = 256
    keyframe_hidden: int = 512
    iterations: int = 3
    max_steps: int = 8  # size of the step-embedding table
    max_transition: int = 70
    context_frames: int = CONTEXT_FRAMES
    target_frames: int = TARGET_FRAMES
    mode: str = MaskMode.pmt.value

    @property
    def frame_size(self) -> int:
        return self.njoints * 6 + 8

    @property
    def max_window(self) -> int:
        return self.context_frames + self.max_transition + self.target_frames

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> PMTConfig:
        return PMTConfig(**d)


def masked_count(nmissing: int, step: int, nsteps: int) -> int:
    """How many of n missing frames stay hidden at step `step` of `nsteps` (linear decrease)."""
    if nsteps <= 0 or not 0 <= step < nsteps:
        raise ValueError(f"step must be in [0, {nsteps}), got {step}")
    return math.ceil(nmissing * (nsteps - step) / nsteps)


class TransitionNetwork(Protocol):
    """A trained PMT as the blender runs it, whatever runs it (torch `PMTModel`, `OnnxNetwork`)."""

    cfg: PMTConfig

    def infer(self, x: np.ndarray, nmissing: np.ndarray, nvalid: np.ndarray, iterations: int) -> np.ndarray:
        """x (B, T, D) float32 windows (`PMTModel.forward`), nmissing and nvalid (B,) int64 ->
        (B, T, D) float32, the state after the last of `iterations` iterations."""
        ...


__all__ = ["MaskMode", "PMTConfig", "TransitionNetwork", "masked_count"]
