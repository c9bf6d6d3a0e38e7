"""From frames to the model's windows and back (one code path for training, eval and service).

A window is [context C frames][n missing frames][target G frames]. It is moved to the
canonical frame of its last context frame (`representation`), the missing frames are filled
with the interpolation baseline as the model's first guess, and encoded as x (B, T, D).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.blender.domain.baselines import interpolation
from services.blender.domain.representation import (
    CONTEXT_FRAMES,
    TARGET_FRAMES,
    canonical_transform,
    decode_frames,
    encode_frames,
    from_canonical,
    layout_for,
    to_canonical,
)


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
    layout = layout_for(njoints)
    lengths = [len(w.context_rot) + w.nmissing + len(w.target_rot) for w in windows]
    total = max(lengths)
    x = np.zeros((len(windows), total, layout.size), dtype=np.float32)
    xt = np.zeros_like(x) if truth is not None else None
    transforms = []
    for i, w in enumerate(windows):
        yaw, origin = canonical_transform(w.context_rot[-1, 0], w.context_root[-1])
        rot = np.concatenate([w.context_rot, w.target_rot])
        root = np.concatenate([w.context_root, w.target_root])
        rot_c, root_c = to_canonical(rot, root, yaw, origin)
        ctx = len(w.context_rot)
        fill_rot, fill_root = interpolation(rot_c[:ctx], root_c[:ctx], rot_c[ctx:], root_c[ctx:], w.nmissing)
        n = w.nmissing
        all_rot = np.concatenate([rot_c[:ctx], fill_rot, rot_c[ctx:]])
        all_root = np.concatenate([root_c[:ctx], fill_root, root_c[ctx:]])
        contacts = np.concatenate([w.context_contacts, np.zeros((n, 4)), w.target_contacts])
        masked = np.zeros(lengths[i], dtype=bool)
        masked[ctx : ctx + n] = True
        x[i, : lengths[i]] = encode_frames(all_rot, all_root, contacts, masked)
        if truth is not None and xt is not None:
            t_rot, t_root, t_con = truth[i]
            t_rot_c, t_root_c = to_canonical(t_rot, t_root, yaw, origin)
            xt[i, : lengths[i]] = x[i, : lengths[i]]
            xt[i, ctx : ctx + n] = encode_frames(t_rot_c, t_root_c, t_con, np.ones(n, dtype=bool))
        transforms.append((yaw, origin))
    return x, np.array([w.nmissing for w in windows]), np.array(lengths), transforms, xt


def decode_windows(
    x: np.ndarray, windows: list[Window], transforms: list[tuple[np.ndarray, np.ndarray]]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Model output (B, T, D) -> per window the generated frames in world coordinates:
    (rot (n, J, 4), root (n, 3), contacts (n, 4))."""
    njoints = windows[0].context_rot.shape[1]
    out = []
    for i, w in enumerate(windows):
        ctx = len(w.context_rot)
        rot, root, contacts = decode_frames(x[i, ctx : ctx + w.nmissing], njoints)
        yaw, origin = transforms[i]
        rot_w, root_w = from_canonical(rot, root, yaw, origin)
        out.append((rot_w, root_w, contacts))
    return out


def windows_at(rotations, root, contacts, starts, nmissing: int):  # noqa: ANN001 - (T, J, 4), (T, 3), (T, 4)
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
