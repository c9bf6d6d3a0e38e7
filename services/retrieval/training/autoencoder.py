"""Training the matching-feature autoencoder (services.retrieval.domain.autoencoder) on the
training split of a database: `storymotion train features`, and a first build of the retrieval
artifacts for a skeleton the shipped checkpoint does not fit.
"""

from __future__ import annotations

import json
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
from services.retrieval.domain.autoencoder import HIDDEN, WINDOW, WindowAutoencoder, WindowSampler
from services.retrieval.domain.features import LATENT_SIZE, character_frames

if TYPE_CHECKING:
    from motiondb.database import MotionDatabase

log = logging.getLogger("storymotion.retrieval.autoencoder")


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


def train_features(db: MotionDatabase, path: Path, *, epochs: int = 6, seed: int = 0) -> dict:
    """Train the autoencoder and save autoencoder.pt; returns the training report."""
    path.mkdir(parents=True, exist_ok=True)
    origin, facing = character_frames(db)
    checkpoint, report = train_autoencoder(db, origin, facing, epochs=epochs, seed=seed)
    torch.save(checkpoint, path / "autoencoder.pt")
    (path / "autoencoder.json").write_text(json.dumps({"db_version": db.version, **report}, indent=1))
    return report
