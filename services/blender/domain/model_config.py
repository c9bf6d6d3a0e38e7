"""The PMT network's configuration and mask modes, and the interface every runtime of it offers.

Kept apart from `model` (torch) so that serving, which runs the exported network
(`onnx_runtime`), never imports torch: its import alone is most of a CLI start.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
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
    """The network's architecture. Its defaults are the shipped checkpoints' config (their card,
    services/blender/checkpoints/card.json; tests/blender/test_model_config.py holds them equal),
    and what training and `storymotion train blender` build unless told otherwise. A loaded
    network takes its checkpoint's config (`from_dict`), never these defaults."""

    njoints: int
    d_model: int = 128
    nlayers: int = 4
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
        """A checkpoint's config: every field present and an integer (`mode` a MaskMode), else a
        ValueError naming the field (the weights were built with exactly these numbers)."""
        names = [f.name for f in fields(PMTConfig)]
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise ValueError(f"the PMT config has fields this code does not know: {', '.join(unknown)}")
        for name in names:
            if name not in d:
                raise ValueError(f"the PMT config has no {name!r}")
            value = d[name]
            if name == "mode":
                if value not in {m.value for m in MaskMode}:
                    raise ValueError(f"the PMT config's mode must be one of {', '.join(m.value for m in MaskMode)}, "
                                     f"got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"the PMT config's {name} must be a positive integer, got {value!r}")
        return PMTConfig(**d)


# The architecture's defaults by name (training's TrainConfig starts from them).
PMT_DEFAULTS: dict[str, int | str] = {f.name: f.default for f in fields(PMTConfig) if f.default is not MISSING}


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


__all__ = ["PMT_DEFAULTS", "MaskMode", "PMTConfig", "TransitionNetwork", "masked_count"]
