"""The learned features: an autoencoder over short windows of whole-body motion (Sec. 3.2).

Input of frame i: every joint's position over the WINDOW frames [i - 8, i + 8) (clamped to
the clip), in frame i's character space, z-scored per input dim -> (WINDOW * J * 3,). An MLP
encodes it to LATENT_SIZE numbers that carry pose, its change over half a second and style;
the decoder reconstructs the window (mean squared error). Small on purpose: about half a
million parameters, trained on the training split (motiondb.splits) in a minute or two on CPU
(services/retrieval/training/autoencoder.py). The checkpoint stores the weights, the input
normalisation and the database version; this module encodes with it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from services.retrieval.domain.features import LATENT_SIZE, clip_bounds, to_character

if TYPE_CHECKING:
    from motiondb.database import MotionDatabase

WINDOW = 16
HIDDEN = 256


class WindowAutoencoder(nn.Module):
    def __init__(self, ninputs: int, latent: int = LATENT_SIZE, hidden: int = HIDDEN) -> None:
        super().__init__()
        self.encoder = nn.Sequential(
            nn.Linear(ninputs, hidden), nn.ELU(), nn.Linear(hidden, hidden), nn.ELU(), nn.Linear(hidden, latent)
        )
        self.decoder = nn.Sequential(
            nn.Linear(latent, hidden), nn.ELU(), nn.Linear(hidden, hidden), nn.ELU(), nn.Linear(hidden, ninputs)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(x))


class WindowSampler:
    """Builds autoencoder inputs (B, WINDOW * J * 3) float32 for frame indices, on demand."""

    def __init__(self, db: MotionDatabase, origin: np.ndarray, facing_deg: np.ndarray) -> None:
        self.positions = np.asarray(db.positions, dtype=np.float32)
        self.origin = origin
        self.facing = facing_deg
        self.starts, self.stops = clip_bounds(db)
        self.ninputs = WINDOW * db.skeleton.njoints * 3

    def inputs(self, frames: np.ndarray) -> np.ndarray:
        offsets = np.arange(WINDOW) - WINDOW // 2
        idx = np.clip(frames[:, None] + offsets[None, :], self.starts[frames, None], self.stops[frames, None] - 1)
        window = self.positions[idx].astype(np.float64)  # (B, W, J, 3)
        b, w, j, _ = window.shape
        local = to_character(window.reshape(b, w * j, 3), self.origin[frames], self.facing[frames])
        return local.reshape(b, -1).astype(np.float32)


def load_checkpoint(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


def encode_all(
    db: MotionDatabase, origin: np.ndarray, facing_deg: np.ndarray, checkpoint: dict, chunk: int = 8192
) -> np.ndarray:
    """Latent codes (N, LATENT_SIZE) float32 of every database frame."""
    sampler = WindowSampler(db, origin, facing_deg)
    if checkpoint["ninputs"] != sampler.ninputs:
        raise ValueError(f"autoencoder expects {checkpoint['ninputs']} inputs, the database gives {sampler.ninputs}")
    model = WindowAutoencoder(sampler.ninputs, checkpoint["latent"], checkpoint["hidden"])
    model.load_state_dict(checkpoint["state_dict"])
    model.eval()
    mean, std = checkpoint["input_mean"].numpy(), checkpoint["input_std"].numpy()
    out = np.empty((db.nframes, checkpoint["latent"]), dtype=np.float32)
    with torch.no_grad():
        for at in range(0, db.nframes, chunk):
            frames = np.arange(at, min(at + chunk, db.nframes))
            x = torch.from_numpy((sampler.inputs(frames) - mean) / std)
            out[frames] = model.encoder(x).numpy()
    return out
