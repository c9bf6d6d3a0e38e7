"""Training the Progressive Mask Transformer on the motion database (CPU, time-bounded).

Data: windows of [10 context][n missing][2 target] frames cut from the clips of the training
split (motiondb.splits.is_validation holds whole files out); n is drawn uniformly from
[min_transition, max_transition] (5..60) per batch, as in the paper. Start frames are indexed
once; the frames themselves stay in the database's arrays (read into memory once).

Time bound: training stops after `steps` optimiser steps (when given) or at `max_minutes`,
whichever comes first; the learning rate follows a warm-up and a cosine decay over
progress = max(elapsed / max_minutes, step / steps), so the decay completes either way.
A checkpoint (with a quick validation) is written every `checkpoint_minutes` and at the end,
so a usable one exists if the run is cut short.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from motiondb.database import MotionDatabase
from motiondb.splits import split_clip_ids
from services.blender.domain.checkpoint import load_checkpoint, save_checkpoint
from services.blender.domain.model import MaskMode, PMTConfig, PMTModel, count_parameters
from services.blender.domain.model_config import PMT_DEFAULTS
from services.blender.domain.representation import CONTEXT_FRAMES, TARGET_FRAMES
from services.blender.domain.transition_methods import learned_methods
from services.blender.domain.windows import Window, encode_windows, windows_at
from services.blender.training.augment import Augmentation, mirrored_frames, source_frames, time_warped
from services.blender.training.kinematics import TorchSkeleton
from services.blender.training.losses import LossWeights, blend_losses

log = logging.getLogger("storymotion.blender.train")


@dataclass
class TrainConfig:
    # the architecture: the shipped checkpoints' unless told otherwise (model_config.PMTConfig)
    mode: str = MaskMode.pmt.value
    d_model: int = int(PMT_DEFAULTS["d_model"])
    nlayers: int = int(PMT_DEFAULTS["nlayers"])
    nheads: int = int(PMT_DEFAULTS["nheads"])
    d_ff: int = int(PMT_DEFAULTS["d_ff"])
    iterations: int = int(PMT_DEFAULTS["iterations"])
    batch_size: int = 32
    lr: float = 5e-4
    warmup_steps: int = 50
    steps: int | None = None  # fixed number of steps; None = estimate from max_minutes
    max_minutes: float = 30.0
    checkpoint_minutes: float = 5.0
    min_transition: int = 5
    max_transition: int = 60
    stride: int = 4  # between indexed start frames
    seed: int = 0
    threads: int = 1
    log_every: int = 20
    # how the r iterations' losses are combined: "final" (only the last output is scored, so the
    # earlier passes are free to be coarse drafts), "increasing" (iteration i weighs i + 1) or
    # "mean" (each 1/r, the recipe of the first committed checkpoint); see the checkpoint README
    iteration_weighting: str = "final"
    weights: LossWeights = field(default_factory=LossWeights)
    # augmentation of the training windows (validation windows are never augmented)
    mirror: float = 0.0  # share of windows from the mirrored takes
    speed_min: float = 1.0  # speed factors, log-uniform in [speed_min, speed_max]
    speed_max: float = 1.0
    # fine-tuning: start from this checkpoint's weights and input statistics (same architecture)
    init: str | None = None

    def __post_init__(self) -> None:
        iteration_weights(self.iteration_weighting, max(1, self.iterations))  # refuse a bad name up front
        self.augmentation  # noqa: B018 - refuse a bad range up front

    @property
    def augmentation(self) -> Augmentation:
        return Augmentation(self.mirror, self.speed_min, self.speed_max)


class WindowSampler:
    """Random windows from the frames of the given clips (world coordinates)."""

    def __init__(
        self,
        db: MotionDatabase,
        clip_ids: list[int],
        stride: int,
        min_len: int,
        seed: int,
        augmentation: Augmentation | None = None,
    ) -> None:
        starts, avail = [], []
        for cid in clip_ids:
            clip = db.clips[cid]
            for s in range(0, clip.nframes - min_len + 1, stride):
                starts.append(clip.start + s)
                avail.append(clip.nframes - s)
        self.starts = np.asarray(starts, dtype=np.int64)
        self.avail = np.asarray(avail, dtype=np.int64)
        lo, hi = (int(self.starts.min()), int((self.starts + self.avail).max())) if len(starts) else (0, 0)
        # the frames of these clips, read once into memory
        self.offset = lo
        self.rotations = np.asarray(db.rotations[lo:hi], dtype=np.float64)
        self.root = np.asarray(db.root_positions[lo:hi], dtype=np.float64)
        self.contacts = np.asarray(db.contacts[lo:hi], dtype=np.float64)
        self.rng = np.random.default_rng(seed)
        self.augmentation = augmentation or Augmentation()
        self.mirrored = (
            mirrored_frames(db.skeleton, self.rotations, self.root, self.contacts)
            if self.augmentation.mirror > 0
            else None
        )

    def __len__(self) -> int:
        return len(self.starts)

    def sample(self, batch: int, nmissing: int) -> tuple[list[Window], list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        need = CONTEXT_FRAMES + nmissing + TARGET_FRAMES
        ok = np.flatnonzero(self.avail >= need)
        if len(ok) == 0:
            raise ValueError(f"no clip is long enough for a {nmissing}-frame transition")
        if not self.augmentation.active:
            picks = self.starts[self.rng.choice(ok, size=batch)] - self.offset
            return windows_at(self.rotations, self.root, self.contacts, picks, nmissing)
        return self._augmented(batch, need, nmissing)

    def _augmented(self, batch: int, need: int, nmissing: int):  # noqa: ANN202 - as sample()
        aug = self.augmentation
        speeds = aug.speeds(self.rng, batch)
        flips = self.rng.random(batch) < aug.mirror
        windows, truth = [], []
        for speed, flip in zip(speeds, flips, strict=True):
            span = source_frames(need, float(speed))
            ok = np.flatnonzero(self.avail >= span)
            if len(ok) == 0:  # no take long enough at this speed: play it as captured
                speed, span = 1.0, need
                ok = np.flatnonzero(self.avail >= need)
            start = int(self.starts[self.rng.choice(ok)] - self.offset)
            rot, root, contacts = (
                self.mirrored if flip and self.mirrored is not None else (self.rotations, self.root, self.contacts)
            )
            frames = time_warped(rot, root, contacts, start, need, float(speed))
            w, t = windows_at(*frames, [0], nmissing)
            windows += w
            truth += t
        return windows, truth


def iteration_weights(kind: str, iterations: int) -> list[float]:
    """Weights (summing to 1) of the losses of the r iterations' outputs."""
    if kind == "mean":
        raw = [1.0] * iterations
    elif kind == "increasing":
        raw = [float(i + 1) for i in range(iterations)]
    elif kind == "final":
        raw = [0.0] * (iterations - 1) + [1.0]
    else:
        raise ValueError(f"iteration_weighting must be mean, increasing or final, got {kind!r}")
    total = sum(raw)
    return [w / total for w in raw]


def batch_tensors(
    windows: list[Window], truth: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    x, nmissing, nvalid, _, xt = encode_windows(windows, truth)
    return torch.from_numpy(x), torch.from_numpy(nmissing), torch.from_numpy(nvalid), torch.from_numpy(xt)


def model_config(cfg: TrainConfig, njoints: int) -> PMTConfig:
    return PMTConfig(
        njoints=njoints,
        d_model=cfg.d_model,
        nlayers=cfg.nlayers,
        nheads=cfg.nheads,
        d_ff=cfg.d_ff,
        iterations=cfg.iterations,
        mode=cfg.mode,
    )


@torch.no_grad()
def quick_validation(
    model: PMTModel,
    skel: TorchSkeleton,
    sampler: WindowSampler,
    lengths: tuple[int, ...] = (15, 30, 60),
    per_length: int = 48,
) -> dict:
    """Mean L2P (metres, per joint per generated frame) on fixed validation windows."""
    model.eval()
    rng_state = sampler.rng.bit_generator.state
    sampler.rng = np.random.default_rng(1234)
    out = {}
    for n in lengths:
        windows, truth = sampler.sample(per_length, n)
        x, nm, nv, xt = batch_tensors(windows, truth)
        pred = model(x, nm, nv)[-1]
        j = skel.njoints
        p, _ = skel.forward_kinematics(pred[..., : j * 6].reshape(*pred.shape[:2], j, 6), pred[..., j * 6 : j * 6 + 3])
        t, _ = skel.forward_kinematics(xt[..., : j * 6].reshape(*xt.shape[:2], j, 6), xt[..., j * 6 : j * 6 + 3])
        err = (p - t).norm(dim=-1)[:, CONTEXT_FRAMES : CONTEXT_FRAMES + n]
        base = x  # the interpolated input is the interpolation baseline
        b, _ = skel.forward_kinematics(base[..., : j * 6].reshape(*base.shape[:2], j, 6), base[..., j * 6 : j * 6 + 3])
        berr = (b - t).norm(dim=-1)[:, CONTEXT_FRAMES : CONTEXT_FRAMES + n]
        out[str(n)] = {"l2p": round(float(err.mean()), 4), "interpolation_l2p": round(float(berr.mean()), 4)}
    sampler.rng = np.random.default_rng()
    sampler.rng.bit_generator.state = rng_state
    model.train()
    return out


@torch.no_grad()
def measure_normalisation(
    sampler: WindowSampler, cfg: TrainConfig, batches: int = 24
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(x mean, x std) of the frame features over whole windows and the std of the correction
    (truth - interpolation) over missing frames, from random training windows."""
    rng_state = sampler.rng.bit_generator.state
    xs, res = [], []
    rng = np.random.default_rng(cfg.seed + 99)
    for _ in range(batches):
        n = int(rng.integers(cfg.min_transition, cfg.max_transition + 1))
        x, nm, nv, xt = batch_tensors(*sampler.sample(32, n))
        valid = torch.arange(x.shape[1])[None, :] < nv[:, None]
        xs.append(xt[valid][:, :-1])
        miss = xt[..., -1] > 0.5
        nrot = xt.shape[-1] - 1 - 4
        res.append((xt - x)[miss][:, :nrot])
    sampler.rng.bit_generator.state = rng_state
    allx, allr = torch.cat(xs), torch.cat(res)
    return allx.mean(0), allx.std(0), allr.std(0)


def train(db: MotionDatabase, cfg: TrainConfig, out_path: Path, log_path: Path | None = None) -> dict:
    """Train one variant; write the checkpoint to out_path. Returns the summary dict."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    train_ids, val_ids = split_clip_ids(db.clips)
    if not train_ids or not val_ids:  # a small database of the user's own takes: no held-out file
        log.warning("the database has %d training and %d held-out clips (motiondb.splits); validating on "
                    "all of them", len(train_ids), len(val_ids))
        train_ids = val_ids = train_ids + val_ids
    min_len = CONTEXT_FRAMES + cfg.min_transition + TARGET_FRAMES
    sampler = WindowSampler(db, train_ids, cfg.stride, min_len, cfg.seed, cfg.augmentation)
    val_sampler = WindowSampler(db, val_ids, 8, min_len, cfg.seed + 1)
    skel = TorchSkeleton(db.skeleton)
    feet = db.body_parts
    foot_joints = (feet.left_ankle, feet.left_toe, feet.right_ankle, feet.right_toe)
    if cfg.init:
        model, _ = load_checkpoint(Path(cfg.init), db.skeleton)
        wanted = model_config(cfg, db.skeleton.njoints)
        differ = [f"{k} {getattr(model.cfg, k)}, not {getattr(wanted, k)}"
                  for k in ("mode", "d_model", "nlayers", "nheads", "d_ff", "iterations")
                  if getattr(model.cfg, k) != getattr(wanted, k)]
        if differ:  # the summary would record an architecture the weights do not have
            raise ValueError(f"init checkpoint {cfg.init} differs from the configuration: {'; '.join(differ)}")
        model.train()
    else:
        model = PMTModel(model_config(cfg, db.skeleton.njoints))
        model.set_normalisation(*measure_normalisation(sampler, cfg))
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=1e-4)
    rng = np.random.default_rng(cfg.seed + 7)
    log.info(
        "training %s: %d params, %d train windows starts, %d validation",
        cfg.mode,
        count_parameters(model),
        len(sampler),
        len(val_sampler),
    )
    logf = open(log_path, "a") if log_path else None  # noqa: SIM115 - closed below

    def emit(record: dict) -> None:
        line = json.dumps(record)
        log.info(line)
        if logf:
            logf.write(line + "\n")
            logf.flush()

    meta_base = {
        "train_config": {**asdict(cfg), "weights": cfg.weights.to_dict()},
        "db_version": db.version,
        "split": "motiondb.splits.is_validation (whole files held out)",
        "train_clips": len(train_ids),
        "validation_clips": len(val_ids),
        "parameters": count_parameters(model),
    }

    t0 = time.monotonic()
    total_steps = cfg.steps
    last_ckpt = t0
    running: dict[str, float] = {}
    step = 0
    while True:
        if total_steps is not None and step >= total_steps:
            break
        elapsed = time.monotonic() - t0
        if elapsed > cfg.max_minutes * 60:
            emit({"event": "time_limit", "step": step, "elapsed_s": round(elapsed, 1)})
            break
        # progress in [0, 1]: by time, or by steps when they are fixed and come first, so the
        # cosine decay is complete whichever of the two limits ends the run
        progress = elapsed / (cfg.max_minutes * 60)
        if total_steps:
            progress = max(progress, step / total_steps)
        lr = cfg.lr * min(1.0, (step + 1) / cfg.warmup_steps) * 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))
        for group in opt.param_groups:
            group["lr"] = lr
        nmissing = int(rng.integers(cfg.min_transition, cfg.max_transition + 1))
        x, nm, nv, xt = batch_tensors(*sampler.sample(cfg.batch_size, nmissing))
        outputs = model(x, nm, nv)
        missing = xt[..., -1] > 0.5
        scored = [
            (w, blend_losses(o, xt, missing, skel, foot_joints, cfg.weights))
            for w, o in zip(iteration_weights(cfg.iteration_weighting, len(outputs)), outputs, strict=True)
            if w > 0
        ]
        loss = torch.stack([w * terms["total"] for w, terms in scored]).sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        for k, v in scored[-1][1].items():  # the final output's terms
            running[k] = running.get(k, 0.0) + float(v.detach())
        step += 1
        if step % cfg.log_every == 0:
            emit(
                {
                    "step": step,
                    "elapsed_s": round(time.monotonic() - t0, 1),
                    "lr": round(lr, 6),
                    **{k: round(v / cfg.log_every, 5) for k, v in running.items()},
                }
            )
            running = {}
        if time.monotonic() - last_ckpt > cfg.checkpoint_minutes * 60:
            save_checkpoint(out_path, model, db.skeleton, db.version, {**meta_base, "steps": step, "partial": True})
            emit(
                {
                    "event": "checkpoint",
                    "step": step,
                    "quick_validation": quick_validation(model, skel, val_sampler, per_length=32),
                }
            )
            last_ckpt = time.monotonic()
    val = quick_validation(model, skel, val_sampler)
    summary = {
        **meta_base,
        "steps": step,
        "train_seconds": round(time.monotonic() - t0, 1),
        "partial": False,
        "quick_validation": val,
    }
    save_checkpoint(out_path, model, db.skeleton, db.version, summary)
    emit({"event": "done", **{k: summary[k] for k in ("steps", "train_seconds", "quick_validation")}})
    if logf:
        logf.close()
    return summary


def variant_file(mode: str) -> str:
    """The checkpoint file of the learned method trained in mask mode `mode` (the blender's
    registry names it, so the service loads what training writes)."""
    for method in learned_methods().values():
        if method.mask_mode is not None and method.mask_mode.value == mode and method.checkpoint:
            return method.checkpoint
    raise ValueError(f"no learned transition method has mask mode {mode!r}")


def train_variants(
    db: MotionDatabase,
    base: TrainConfig,
    out_dir: Path,
    total_minutes: float,
    pmt_share: float,
    variants: list[str],
    log_path: Path | None,
) -> dict:
    """Train the model and its ablations one after the other within `total_minutes`.

    The first variant (normally pmt) gets `pmt_share` of the time and fixes the number of
    optimiser steps; the others are trained for the same number of steps on the same data
    stream (same seed), each within what is left of the time.
    """
    t0 = time.monotonic()
    results = {}
    steps = base.steps
    for k, mode in enumerate(variants):
        left = total_minutes - (time.monotonic() - t0) / 60
        minutes = total_minutes * pmt_share if k == 0 else left / (len(variants) - k)
        cfg = TrainConfig(
            **{**asdict(base), "weights": base.weights, "mode": mode, "steps": steps, "max_minutes": max(0.5, minutes)}
        )
        results[mode] = train(db, cfg, out_dir / variant_file(mode), log_path)
        if steps is None:
            steps = results[mode]["steps"]
    return results
