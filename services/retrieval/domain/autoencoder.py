"""The learned features: an autoencoder over short windows of whole-body motion (Sec. 3.2).

Input of frame i: every joint's position over the WINDOW frames [i - 8, i + 8) (clamped to
the clip), in frame i's character space, z-scored per input dim -> (WINDOW * J * 3,). An MLP
encodes it to LATENT_SIZE numbers that carry pose, its change over half a second and style;
the decoder reconstructs the window (mean squared error). Small on purpose: about half a
million parameters, trained on the training split (motiondb.splits) in a minute or two on CPU.
The checkpoint stores the weights, the input normalisation and the database version.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from motiondb.splits import is_validation
from services.retrieval.domain.features import LATENT_SIZE, clip_bounds, to_character

if TYPE_CHECKING:
    from motiondb.database import MotionDatabase

log = logging.getLogger("storymotion.retrieval.autoencoder")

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

    def __init__(self, db, origin: np.ndarray, facing_deg: np.ndarray) -> None:  # noqa: ANN001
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


def train_autoencoder(
    db: MotionDatabase,
    origin: np.ndarray,
    facing_deg: np.ndarray,
    *,
    epochs: int = 6,
    seed: int = 0,
    batch_size: int = 256,
    stride: int = 2,
) -> tuple[dict, dict]:
    """Train on the training split; returns (checkpoint dict, report dict with losses)."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    sampler = WindowSampler(db, origin, facing_deg)
    held_out = np.array([is_validation(c) for c in db.clips])[db.frame_clip]
    frames = np.arange(0, db.nframes, stride)
    train_frames, val_frames = frames[~held_out[frames]], frames[held_out[frames]]
    probe = sampler.inputs(rng.choice(train_frames, size=min(20000, len(train_frames)), replace=False))
    mean, std = probe.mean(axis=0), np.maximum(probe.std(axis=0), 1e-3)
    model = WindowAutoencoder(sampler.ninputs)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
    val_pick = (
        rng.choice(val_frames, size=min(8192, len(val_frames)), replace=False)
        if len(val_frames)
        else train_frames[:1024]
    )
    val_x = torch.from_numpy((sampler.inputs(val_pick) - mean) / std)
    losses = []
    t0 = time.perf_counter()
    nbatches = -(-len(train_frames) // batch_size)
    # a progress bar on a terminal (passed explicitly: the CLI's quiet default turns others off)
    bar = tqdm(total=epochs * nbatches, desc="training the matching autoencoder", unit="batch", file=sys.stderr,
               disable=not sys.stderr.isatty(), leave=False)
    for epoch in range(epochs):
        model.train()
        order = rng.permutation(train_frames)
        total, count = 0.0, 0
        for at in range(0, len(order), batch_size):
            bar.update(1)
            x = torch.from_numpy((sampler.inputs(order[at : at + batch_size]) - mean) / std)
            loss = nn.functional.mse_loss(model(x), x)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(x)
            count += len(x)
        sched.step()
        model.eval()
        with torch.no_grad():
            val = float(nn.functional.mse_loss(model(val_x), val_x))
        losses.append({"epoch": epoch + 1, "train_mse": total / count, "validation_mse": val})
        log.info(
            "autoencoder epoch %d/%d: train %.4f validation %.4f (%.0f s)",
            epoch + 1,
            epochs,
            total / count,
            val,
            time.perf_counter() - t0,
        )
    bar.close()
    checkpoint = {
        "db_version": db.version,
        "joint_names": list(db.skeleton.joint_names),
        "window": WINDOW,
        "latent": LATENT_SIZE,
        "hidden": HIDDEN,
        "ninputs": sampler.ninputs,
        "input_mean": torch.from_numpy(mean),
        "input_std": torch.from_numpy(std),
        "state_dict": model.state_dict(),
    }
    report = {
        "epochs": losses,
        "train_windows": int(len(train_frames)),
        "validation_windows": int(len(val_pick)),
        "seconds": round(time.perf_counter() - t0, 1),
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    return checkpoint, report


def load_checkpoint(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


def encode_all(db, origin: np.ndarray, facing_deg: np.ndarray, checkpoint: dict, chunk: int = 8192) -> np.ndarray:  # noqa: ANN001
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
