"""From frames to the model's windows and back (one code path for training, eval and service).

A window is [context C frames][n missing frames][target G frames]. It is moved to the
canonical frame of its last context frame (`representation`), the missing frames are filled
with the interpolation baseline as the model's first guess, and encoded as x (B, T, D).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from services.blender.domain.baselines import interpolation
from services.blender.domain.representation import (
    CONTEXT_FRAMES,
    TARGET_FRAMES,
    canonical_transform,
    decode_frames,
    encode_frames,
    from_canonical,
    to_canonical,
)

K = TypeVar("K")


@dataclass(frozen=True)
class Window:
    """One transition problem in world coordinates."""

    context_rot: np.ndarray  # (C, J, 4) local quats
    context_root: np.ndarray  # (C, 3) metres, world
    context_contacts: np.ndarray  # (C, 4) 0/1
    target_rot: np.ndarray  # (G, J, 4)
    target_root: np.ndarray  # (G, 3)
    target_contacts: np.ndarray  # (G, 4)
    nmissing: int  # frames to generate
    # Real frames right after the target, when known: the model never sees them; the seam
    # correction continues the target from its first three frames (C2 needs three).
    after_rot: np.ndarray | None = None  # (A, J, 4)
    after_root: np.ndarray | None = None  # (A, 3)

    def seam_target(self) -> tuple[np.ndarray, np.ndarray]:
        """(rot (G + A, J, 4), root (G + A, 3)): the target and the frames after it."""
        if self.after_rot is None or self.after_root is None or len(self.after_rot) == 0:
            return self.target_rot, self.target_root
        return np.concatenate([self.target_rot, self.after_rot]), np.concatenate([self.target_root, self.after_root])


def indices_by_key(keys: Iterable[K]) -> dict[K, list[int]]:
    """{key: the indices that have it, in order}: windows of equal lengths go through one
    vectorised call together (per window, a dozen numpy calls on tiny arrays cost more)."""
    groups: dict[K, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    return groups


def encode_windows(
    windows: list[Window], truth: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[np.ndarray, np.ndarray]], np.ndarray | None]:
    """Windows -> (x (B, T, D) float32 padded to the longest, nmissing (B,), nvalid (B,),
    canonical transforms [(yaw_deg, origin (3,))], x_truth (B, T, D) or None).

    truth: optional ground-truth missing frames per window (rot (n, J, 4), root (n, 3),
    contacts (n, 4)), for training and evaluation.
    """
    if not windows:
        raise ValueError("no windows")
    njoints = windows[0].context_rot.shape[1]
    lengths = [len(w.context_rot) + w.nmissing + len(w.target_rot) for w in windows]
    batch, total = len(windows), max(lengths)
    # Canonical frames of every window laid out in padded arrays, then one vectorised 6D
    # encoding for the batch (per window it was a third of a 60-window call's time).
    rot_all = np.zeros((batch, total, njoints, 4))
    rot_all[..., 0] = 1.0  # padding: identity rotations
    root_all = np.zeros((batch, total, 3))
    contacts_all = np.zeros((batch, total, 4))
    masked_all = np.zeros((batch, total), dtype=bool)
    transform_of: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    # canonicalised and filled per group of equal (context, missing, target) lengths
    groups = indices_by_key((len(w.context_rot), w.nmissing, len(w.target_rot)) for w in windows)
    for (ctx, n, _), members in groups.items():
        known_rot = np.stack([np.concatenate([windows[i].context_rot, windows[i].target_rot]) for i in members])
        known_root = np.stack([np.concatenate([windows[i].context_root, windows[i].target_root]) for i in members])
        yaw, origin = canonical_transform(known_rot[:, ctx - 1, 0], known_root[:, ctx - 1])
        rot_c, root_c = to_canonical(known_rot, known_root, yaw, origin)
        fill_rot, fill_root = interpolation(rot_c[:, :ctx], root_c[:, :ctx], rot_c[:, ctx:], root_c[:, ctx:], n)
        rows = np.array(members)
        end = lengths[members[0]]
        rot_all[rows, :end] = np.concatenate([rot_c[:, :ctx], fill_rot, rot_c[:, ctx:]], axis=1)
        root_all[rows, :end] = np.concatenate([root_c[:, :ctx], fill_root, root_c[:, ctx:]], axis=1)
        for k, i in enumerate(members):
            contacts_all[i, :ctx] = windows[i].context_contacts
            contacts_all[i, ctx + n : end] = windows[i].target_contacts
            masked_all[i, ctx : ctx + n] = True
            transform_of[i] = (yaw[k], origin[k])
    transforms = [transform_of[i] for i in range(batch)]
    valid = (np.arange(total)[None, :] < np.array(lengths)[:, None])[..., None]  # (B, T, 1): padding stays zero
    x = encode_frames(rot_all, root_all, contacts_all, masked_all) * valid
    xt = None
    if truth is not None:
        # the same windows with the true missing frames in place of the interpolation fill
        for i, (w, (yaw, origin)) in enumerate(zip(windows, transforms, strict=True)):
            span = slice(len(w.context_rot), len(w.context_rot) + w.nmissing)
            t_rot, t_root, t_con = truth[i]
            rot_all[i, span], root_all[i, span] = to_canonical(t_rot, t_root, yaw, origin)
            contacts_all[i, span] = t_con
        xt = encode_frames(rot_all, root_all, contacts_all, masked_all) * valid
    return x, np.array([w.nmissing for w in windows]), np.array(lengths), transforms, xt


def decode_windows(
    x: np.ndarray, windows: list[Window], transforms: list[tuple[np.ndarray, np.ndarray]]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Model output (B, T, D) -> per window the generated frames in world coordinates:
    (rot (n, J, 4), root (n, 3), contacts (n, 4))."""
    njoints = windows[0].context_rot.shape[1]
    # one vectorised 6D decoding of every generated frame (padding is never decoded)
    generated = np.concatenate(
        [x[i, len(w.context_rot) : len(w.context_rot) + w.nmissing] for i, w in enumerate(windows)]
    )
    cuts = np.cumsum([w.nmissing for w in windows])[:-1]
    rots, roots, contacts = (np.split(part, cuts) for part in decode_frames(generated, njoints))
    out: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for members in indices_by_key(w.nmissing for w in windows).values():  # one call per transition length
        yaw = np.stack([transforms[i][0] for i in members])
        origin = np.stack([transforms[i][1] for i in members])
        rot_w, root_w = from_canonical(np.stack([rots[i] for i in members]), np.stack([roots[i] for i in members]),
                                       yaw, origin)
        for k, i in enumerate(members):
            out[i] = (rot_w[k], root_w[k], contacts[i])
    return [out[i] for i in range(len(windows))]


def windows_at(
    rotations: np.ndarray, root: np.ndarray, contacts: np.ndarray, starts: Iterable[int], nmissing: int
) -> tuple[list[Window], list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """Windows [context][nmissing][target] cut at `starts` from frame arrays (one clip or a
    concatenation), with their ground-truth missing frames (rot, root, contacts); the one place
    that lays a window out, shared by training and evaluation."""
    windows, truth = [], []
    c, g = CONTEXT_FRAMES, TARGET_FRAMES
    for s in starts:
        s = int(s)
        m0, m1 = s + c, s + c + nmissing
        windows.append(
            Window(
                rotations[s:m0],
                root[s:m0],
                contacts[s:m0],
                rotations[m1 : m1 + g],
                root[m1 : m1 + g],
                contacts[m1 : m1 + g],
                nmissing,
            )
        )
        truth.append((rotations[m0:m1], root[m0:m1], contacts[m0:m1]))
    return windows, truth
