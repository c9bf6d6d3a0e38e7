"""Torch versions of the motion-core conversions the losses need (6D -> matrix, FK).

Same conventions as motioncore.rotations / motioncore.skeleton: 6D = first two columns of
the rotation matrix (column 0 then column 1), matrices act on column vectors, local rotations.
"""

from __future__ import annotations

import torch

from motioncore.skeleton import Skeleton


def sixd_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (Zhou et al. 2019)."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


class TorchSkeleton:
    """Forward kinematics on a fixed skeleton: local 6D rotations + root -> world positions.

    Joints are processed level by level (all joints at the same depth of the hierarchy in
    one batched product), which is several times faster than joint by joint under autograd.
    """

    def __init__(self, skeleton: Skeleton) -> None:
        self.parents = list(skeleton.parents)
        self.offsets = torch.as_tensor(skeleton.offsets, dtype=torch.float32)
        depth = [0] * len(self.parents)
        for j, p in enumerate(self.parents):
            depth[j] = 0 if p < 0 else depth[p] + 1
        self.levels = [
            (
                torch.tensor([j for j in range(len(depth)) if depth[j] == d]),
                torch.tensor([self.parents[j] for j in range(len(depth)) if depth[j] == d]),
            )
            for d in range(1, max(depth) + 1)
        ]
        # joints in level order, and where each original joint lands in that order
        order = [0] + [int(j) for js, _ in self.levels for j in js]
        self.order = torch.tensor(order)
        self.inverse = torch.argsort(self.order)

    @property
    def njoints(self) -> int:
        return len(self.parents)

    def forward_kinematics(self, rot6d: torch.Tensor, root: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """rot6d (..., J, 6), root (..., 3) -> (positions (..., J, 3), global matrices (..., J, 3, 3))."""
        local = sixd_to_matrix(rot6d)
        glob: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}  # joint -> (matrix, position)
        mats = [local[..., 0:1, :, :]]
        poss = [root[..., None, :]]
        index = {0: 0}  # joint -> row in the concatenation so far
        for joints, parents in self.levels:
            g_all = torch.cat(mats, dim=-3)
            p_all = torch.cat(poss, dim=-2)
            rows = torch.tensor([index[int(p)] for p in parents])
            g_par = g_all[..., rows, :, :]
            p_par = p_all[..., rows, :]
            mats.append(g_par @ local[..., joints, :, :])
            poss.append(p_par + (g_par @ self.offsets[joints][..., None])[..., 0])
            base = len(index)
            for k, j in enumerate(joints.tolist()):
                index[j] = base + k
        del glob
        g = torch.cat(mats, dim=-3)[..., self.inverse, :, :]
        p = torch.cat(poss, dim=-2)[..., self.inverse, :]
        return p, g
