"""Training losses of the Progressive Mask Transformer (paper Appendix A, "Loss Functions").

    L_state = w_c L1(c, c^) + w_r smoothL1(r, r^) + w_p smoothL1(p, p^)
    L_pos   = smoothL1(g, g^) + w_s ||g^'||_1           g: world joint positions by FK
    L_foot  = ||c^ . g^'_foot||_1                       foot speed where contact is predicted
All terms are averaged over the generated (missing) frames only; velocities g' are frame
differences (metres per frame) over the missing frames and their neighbours.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F

from services.blender.domain.representation import layout_for
from services.blender.training.kinematics import TorchSkeleton


@dataclass(frozen=True)
class LossWeights:
    contacts: float = 0.1
    rotations: float = 1.0
    root: float = 1.0
    positions: float = 1.0
    smoothness: float = 0.05
    foot: float = 0.5
    smooth_l1_beta: float = 0.1  # the threshold between the squared and the L1 part

    def to_dict(self) -> dict:
        return asdict(self)


def _masked_mean(values: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Mean of values (B, T, ...) over the entries where weight (B, T) is 1."""
    while weight.dim() < values.dim():
        weight = weight.unsqueeze(-1)
    weight = weight.expand_as(values)
    return (values * weight).sum() / weight.sum().clamp(min=1.0)


def blend_losses(
    pred: torch.Tensor,
    truth: torch.Tensor,
    missing: torch.Tensor,
    skeleton: TorchSkeleton,
    foot_joints: tuple[int, int, int, int],
    weights: LossWeights,
    truth_positions: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """pred, truth (B, T, D); missing (B, T) bool. Returns the named terms and "total"."""
    layout = layout_for(skeleton.njoints)
    njoints = skeleton.njoints
    w = missing.float()
    beta = weights.smooth_l1_beta
    rot_p = pred[..., layout.rot]
    rot_t = truth[..., layout.rot]
    terms = {
        "rotations": _masked_mean(F.smooth_l1_loss(rot_p, rot_t, reduction="none", beta=beta), w),
        "root": _masked_mean(
            F.smooth_l1_loss(pred[..., layout.root], truth[..., layout.root], reduction="none", beta=beta), w
        ),
        "contacts": _masked_mean((pred[..., layout.contacts] - truth[..., layout.contacts]).abs(), w),
    }
    bshape = pred.shape[:2]
    pos_p, _ = skeleton.forward_kinematics(rot_p.reshape(*bshape, njoints, 6), pred[..., layout.root])
    if truth_positions is None:
        truth_positions, _ = skeleton.forward_kinematics(rot_t.reshape(*bshape, njoints, 6), truth[..., layout.root])
    terms["positions"] = _masked_mean(F.smooth_l1_loss(pos_p, truth_positions, reduction="none", beta=beta), w)
    # velocity at frame t = g_t - g_{t-1}; counted where t or t-1 is generated
    vel = pos_p[:, 1:] - pos_p[:, :-1]  # (B, T-1, J, 3)
    wv = (missing[:, 1:] | missing[:, :-1]).float()
    terms["smoothness"] = _masked_mean(vel.abs(), wv)
    contact_p = pred[..., layout.contacts][:, 1:]  # (B, T-1, 4)
    foot_speed = vel[:, :, list(foot_joints)].norm(dim=-1)  # (B, T-1, 4)
    terms["foot"] = _masked_mean(contact_p * foot_speed, wv)
    terms["total"] = (
        weights.contacts * terms["contacts"]
        + weights.rotations * terms["rotations"]
        + weights.root * terms["root"]
        + weights.positions * terms["positions"]
        + weights.smoothness * terms["smoothness"]
        + weights.foot * terms["foot"]
    )
    return terms
