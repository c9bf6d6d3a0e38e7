"""The Progressive Mask Transformer (paper Section 3.3, Appendix A), in torch, for the CPU.

A window is CONTEXT_FRAMES known past frames, n missing frames and TARGET_FRAMES known
frames of the next clip, each frame x_t of size D = J * 6 + 8 (`representation`). One
network of `nlayers` pre-norm transformer blocks is run `iterations` times; each iteration
takes the last output as its input and adds a learned step embedding. Every token also gets
the keyframe positional encoding (an MLP with one hidden layer of 512 units on the offsets,
in seconds, to the last context frame and to the first target frame) and attention uses a
learned relative position table of 2 * T_max - 1 embeddings as keys shared by all layers
(Qin et al. 2022, "Motion Transition Generation with Two-stage Transformers").

Dynamic attention mask: iteration i of r hides, as attention keys, the ceil(n * (r - i) / r)
missing frames farthest from the keyframes (all of them at i = 0); frames near the
keyframes are revealed first, the centre last. `MaskMode` selects the paper's ablations:
    pmt            r iterations, the mask shrinks from iteration to iteration
    no_pg          one pass; the same schedule runs over the layers of that pass
                   (layer l hides ceil(n * (L - l) / L) frames), as in MAT (Li et al. 2022)
    no_pg_no_dam   one pass, every missing frame hidden in every layer (Context Transformer)

Design choice (ours, stated in the checkpoint README): missing frames enter the network filled
with linear/slerp interpolation and the network predicts a correction to its input for
rotations and root, so an untrained network starts at the interpolation baseline. This makes a
one-hour CPU training budget enough to learn useful transitions.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from motioncore import CANONICAL_FPS
from services.blender.domain.model_config import MaskMode, PMTConfig, masked_count
from services.blender.domain.representation import NCONTACTS


def dynamic_mask(nmissing: torch.Tensor, total: int, context: int, step: int, nsteps: int) -> torch.Tensor:
    """(B, T) bool, True where a frame is hidden as an attention key at this step.

    nmissing: (B,) long, missing frames per window (they occupy [context, context + n)).
    The hidden ones are the central `masked_count` of them: the first unmasked frames are the
    ones next to the keyframes, as their inferred values are the most reliable.
    """
    nmissing = nmissing.long()
    count = torch.ceil(nmissing.double() * (nsteps - step) / nsteps).long()  # (B,)
    lo = context + (nmissing - count) // 2  # first hidden frame
    t = torch.arange(total, device=nmissing.device)[None, :]
    return (t >= lo[:, None]) & (t < (lo + count)[:, None])


class RelativeAttention(nn.Module):
    """Multi-head self-attention whose scores add q . E[j - i] from a shared table E."""

    def __init__(self, d_model: int, nheads: int) -> None:
        super().__init__()
        if d_model % nheads:
            raise ValueError(f"d_model {d_model} must be divisible by nheads {nheads}")
        self.nheads, self.dhead = nheads, d_model // nheads
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.out = nn.Linear(d_model, d_model)

    def forward(self, h: torch.Tensor, rel_table: torch.Tensor, key_hidden: torch.Tensor) -> torch.Tensor:
        """h (B, T, d); rel_table (2 T_max - 1, d); key_hidden (B, T) True = not attendable."""
        bsz, total, _ = h.shape
        q, k, v = self.qkv(h).view(bsz, total, 3, self.nheads, self.dhead).permute(2, 0, 3, 1, 4)
        center = (rel_table.shape[0] - 1) // 2
        table = rel_table[center - (total - 1) : center + total].view(2 * total - 1, self.nheads, self.dhead)
        scores = q @ k.transpose(-1, -2)  # (B, H, T, T)
        rel = torch.einsum("bhid,rhd->bhir", q, table)  # (B, H, T, 2T-1), r = (j - i) + T - 1
        idx = torch.arange(total, device=h.device)
        index = (idx[None, :] - idx[:, None] + total - 1).expand(bsz, self.nheads, total, total)
        scores = (scores + torch.gather(rel, -1, index)) / math.sqrt(self.dhead)
        scores = scores.masked_fill(key_hidden[:, None, None, :], float("-inf"))
        attn = torch.softmax(scores, dim=-1)
        y = (attn @ v).transpose(1, 2).reshape(bsz, total, -1)
        return self.out(y)


class Block(nn.Module):
    def __init__(self, cfg: PMTConfig) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(cfg.d_model)
        self.attn = RelativeAttention(cfg.d_model, cfg.nheads)
        self.norm2 = nn.LayerNorm(cfg.d_model)
        self.ff = nn.Sequential(nn.Linear(cfg.d_model, cfg.d_ff), nn.GELU(), nn.Linear(cfg.d_ff, cfg.d_model))

    def forward(self, h: torch.Tensor, rel_table: torch.Tensor, key_hidden: torch.Tensor) -> torch.Tensor:
        h = h + self.attn(self.norm1(h), rel_table, key_hidden)
        return h + self.ff(self.norm2(h))


class PMTModel(nn.Module):
    """x (B, T, D) windows -> refined states, one per iteration (see module docstring)."""

    # buffers (register_buffer in __init__), declared for the type checker: nn.Module's
    # __getattr__ would otherwise type them Tensor | Module
    x_mean: torch.Tensor
    x_std: torch.Tensor
    residual_std: torch.Tensor

    def __init__(self, cfg: PMTConfig) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        self.inp = nn.Linear(cfg.frame_size, d)
        self.keyframe_pe = nn.Sequential(
            nn.Linear(2, cfg.keyframe_hidden), nn.ReLU(), nn.Linear(cfg.keyframe_hidden, d)
        )
        self.step_embedding = nn.Embedding(cfg.max_steps, d)
        self.rel_table = nn.Parameter(torch.randn(2 * cfg.max_window - 1, d) * 0.02)
        self.blocks = nn.ModuleList(Block(cfg) for _ in range(cfg.nlayers))
        self.norm = nn.LayerNorm(d)
        self.head = nn.Linear(d, cfg.frame_size - 1)  # rotations, root, contact logits
        # z-score normalisation of the input frames and the scale of the predicted correction
        # per dimension (rotations, root), measured on training windows (`set_normalisation`)
        nstate = cfg.frame_size - 1
        self.register_buffer("x_mean", torch.zeros(nstate))
        self.register_buffer("x_std", torch.ones(nstate))
        self.register_buffer("residual_std", torch.ones(cfg.njoints * 6 + 3))
        nn.init.zeros_(self.head.weight)  # start as the identity on the (interpolated) input
        nn.init.zeros_(self.head.bias)

    @torch.no_grad()
    def set_normalisation(self, x_mean: torch.Tensor, x_std: torch.Tensor, residual_std: torch.Tensor) -> None:
        self.x_mean.copy_(x_mean)
        self.x_std.copy_(x_std.clamp(min=1e-3))
        self.residual_std.copy_(residual_std.clamp(min=1e-4))

    @property
    def mode(self) -> MaskMode:
        return MaskMode(self.cfg.mode)

    def _keyframe_offsets(self, nmissing: torch.Tensor, total: int) -> torch.Tensor:
        t = torch.arange(total, device=nmissing.device, dtype=torch.float32)[None, :]
        last_context = float(self.cfg.context_frames - 1)
        first_target = (self.cfg.context_frames + nmissing).float()[:, None]
        return torch.stack([(t - last_context).expand(nmissing.shape[0], -1), t - first_target], dim=-1) / CANONICAL_FPS

    def _pass(self, x: torch.Tensor, kf: torch.Tensor, step: int, key_hidden: list[torch.Tensor]) -> torch.Tensor:
        z = torch.cat([(x[..., :-1] - self.x_mean) / self.x_std, x[..., -1:]], dim=-1)
        h = self.inp(z) + kf + self.step_embedding.weight[step]
        for block, hidden in zip(self.blocks, key_hidden, strict=True):
            h = block(h, self.rel_table, hidden)
        return self.head(self.norm(h))

    def forward(
        self, x: torch.Tensor, nmissing: torch.Tensor, nvalid: torch.Tensor | None = None, iterations: int | None = None
    ) -> list[torch.Tensor]:
        """Run the generation.

        x: (B, T, D) windows in the canonical frame; frames [C, C + n) are the missing ones
        (filled with an initial guess, interpolation), [C + n, C + n + TARGET) the target,
        anything after `nvalid` is padding. nmissing: (B,) long. nvalid: (B,) long frames in use
        (default C + n + TARGET). Returns one (B, T, D) state per iteration with the known
        frames kept as given, contacts as probabilities and m_t = 1 on generated frames.
        """
        cfg = self.cfg
        bsz, total, dim = x.shape
        if dim != cfg.frame_size:
            raise ValueError(f"x must be (B, T, {cfg.frame_size}), got {tuple(x.shape)}")
        if total > cfg.max_window:
            raise ValueError(f"window of {total} frames exceeds the model's maximum {cfg.max_window}")
        nmissing = nmissing.to(x.device).long()
        if nvalid is None:
            nvalid = nmissing + cfg.context_frames + cfg.target_frames
        t = torch.arange(total, device=x.device)[None, :]
        padding = t >= nvalid.to(x.device)[:, None]
        missing = (t >= cfg.context_frames) & (t < cfg.context_frames + nmissing[:, None])
        kf = self.keyframe_pe(self._keyframe_offsets(nmissing, total))
        mode = self.mode
        nsteps = 1 if mode is not MaskMode.pmt else (iterations or cfg.iterations)
        nrot = cfg.njoints * 6 + 3
        outputs = []
        state = x
        for step in range(nsteps):
            if mode is MaskMode.pmt:
                hidden = dynamic_mask(nmissing, total, cfg.context_frames, step, nsteps)
                layer_hidden = [hidden | padding] * cfg.nlayers
            elif mode is MaskMode.no_pg:
                layer_hidden = [
                    dynamic_mask(nmissing, total, cfg.context_frames, layer, cfg.nlayers) | padding
                    for layer in range(cfg.nlayers)
                ]
                hidden = layer_hidden[0]
            else:
                hidden = missing
                layer_hidden = [missing | padding] * cfg.nlayers
            inp = state.clone()
            inp[..., -1] = hidden.float()
            out = self._pass(inp, kf, step, layer_hidden)
            pred = torch.cat(
                [state[..., :nrot] + out[..., :nrot] * self.residual_std, torch.sigmoid(out[..., nrot:])], dim=-1
            )
            pred = torch.cat([pred, missing.float()[..., None]], dim=-1)
            state = torch.where(missing[..., None], pred, x)
            outputs.append(state)
        return outputs

    @torch.inference_mode()
    def infer(self, x: np.ndarray, nmissing: np.ndarray, nvalid: np.ndarray, iterations: int) -> np.ndarray:
        """`TransitionNetwork.infer`: numpy in, the last iteration's state out."""
        out = self(torch.from_numpy(x), torch.from_numpy(nmissing), torch.from_numpy(nvalid), iterations=iterations)
        return out[-1].numpy()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


__all__ = ["NCONTACTS", "MaskMode", "PMTConfig", "PMTModel", "count_parameters", "dynamic_mask", "masked_count"]
