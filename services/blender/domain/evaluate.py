"""The paper's blending table (Table: motion blending ablation) on held-out data.

For every transition length n in LENGTHS, the same fixed windows [10 context][n missing][2
target] are cut from validation clips (motiondb.splits, whole files held out) or from a
folder of BVH files of the database's skeleton; each method fills the missing frames and is
scored against the real ones:
    l2p           mean over generated frames and joints of |p^ - p|, metres (world positions by FK)
    l2q           mean over generated frames and joints of |q^ - q|, global rotation quaternions
                  (q^ taken in the hemisphere of q)
    foot_sliding  mean horizontal foot speed (m/s) over generated frames where that foot joint
                  is on the ground (below its height threshold: ankle 0.15 m, toe 0.08 m)
A "ground_truth" row gives the real motion's foot sliding measured the same way. A method
written "pmt@rK" runs the pmt weights for K iterations (an inference-time study of progressive
generation; the trained schedule is r = 3).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from motioncore.bvh import bvh_to_motion, read_bvh
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M
from motioncore.resample import resample_motion
from motioncore.rotations import quat_normalize
from motioncore.skeleton import forward_kinematics
from motiondb.database import MotionDatabase
from motiondb.splits import split_clip_ids
from services.blender.domain.blend import Blender
from services.blender.domain.checkpoint import skeleton_mismatch
from services.blender.domain.representation import CONTEXT_FRAMES, TARGET_FRAMES
from services.blender.domain.transitions import generate_transitions
from services.blender.domain.windows import Window, windows_at

log = logging.getLogger("storymotion.blender.eval")
LENGTHS = (5, 15, 30, 45, 60, 70)


def _frames_from_db(db: MotionDatabase) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    _, val_ids = split_clip_ids(db.clips)
    out = []
    for cid in val_ids:
        c = db.clips[cid]
        sl = slice(c.start, c.stop)
        out.append(
            (
                np.asarray(db.rotations[sl], np.float64),
                np.asarray(db.root_positions[sl], np.float64),
                np.asarray(db.contacts[sl], np.float64),
            )
        )
    return out


def _frames_from_folder(
    db: MotionDatabase, folder: Path, blender: Blender
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    from services.blender.domain.transitions import frame_contacts

    files = sorted(Path(folder).rglob("*.bvh"))
    if not files:
        raise ValueError(f"no .bvh files under {folder}")
    out = []
    for f in files:
        motion = bvh_to_motion(read_bvh(f))
        problem = skeleton_mismatch(db.skeleton, motion.skeleton, tolerance_m=1e-3)
        if problem:
            raise ValueError(f"{f}: not the database's skeleton ({problem})")
        if abs(motion.fps - db.fps) > 0.01 * db.fps:
            motion = resample_motion(motion, db.fps)
        contacts = frame_contacts(db.skeleton, blender.feet, motion.rotations, motion.root_positions, db.fps)
        out.append((motion.rotations, motion.root_positions, contacts))
    return out


def sample_windows(
    clips, nmissing: int, count: int, seed: int
) -> tuple[list[Window], list[tuple[np.ndarray, np.ndarray]]]:
    """Up to `count` windows (and their real missing frames), fixed by `seed` and n."""
    need = CONTEXT_FRAMES + nmissing + TARGET_FRAMES
    starts = [(i, s) for i, (rot, _, _) in enumerate(clips) for s in range(0, len(rot) - need + 1, 5)]
    if not starts:
        return [], []
    rng = np.random.default_rng(seed + nmissing)
    picks = rng.choice(len(starts), size=min(count, len(starts)), replace=False)
    windows, truth = [], []
    for p in sorted(picks):
        i, s = starts[p]
        (window,), ((t_rot, t_root, _),) = windows_at(*clips[i], [s], nmissing)
        windows.append(window)
        truth.append((t_rot, t_root))
    return windows, truth


def _scores(db: MotionDatabase, feet, windows, truth, generated) -> tuple[float, float, float, float]:
    """(l2p, l2q, foot_sliding, ground-truth foot_sliding) over a set of windows."""
    thresholds = np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2)
    l2p, l2q, slide_sum, slide_n, gt_sum, gt_n = [], [], 0.0, 0, 0.0, 0
    for w, (t_rot, t_root), (g_rot, g_root) in zip(windows, truth, generated, strict=True):
        p_t, q_t = forward_kinematics(db.skeleton, t_rot, t_root)
        p_g, q_g = forward_kinematics(db.skeleton, g_rot, g_root)
        l2p.append(np.linalg.norm(p_g - p_t, axis=-1).mean())
        q_g = np.where(np.sum(q_g * q_t, axis=-1, keepdims=True) < 0, -q_g, q_g)
        l2q.append(np.linalg.norm(quat_normalize(q_g) - q_t, axis=-1).mean())
        # sliding over the generated frames, velocities including the frames around them
        c_last = forward_kinematics(db.skeleton, w.context_rot[-1:], w.context_root[-1:])[0]
        t_first = forward_kinematics(db.skeleton, w.target_rot[:1], w.target_root[:1])[0]
        for pos, acc in ((p_g, "gen"), (p_t, "gt")):
            seq = np.concatenate([c_last, pos, t_first])[:, list(feet)]  # (n + 2, 4, 3)
            speed = np.linalg.norm(np.diff(seq[..., [0, 2]], axis=0), axis=-1) * db.fps  # (n + 1, 4)
            low = seq[1:, :, 1] < thresholds[None, :]
            if acc == "gen":
                slide_sum, slide_n = slide_sum + float(speed[low].sum()), slide_n + int(low.sum())
            else:
                gt_sum, gt_n = gt_sum + float(speed[low].sum()), gt_n + int(low.sum())
    return float(np.mean(l2p)), float(np.mean(l2q)), slide_sum / max(slide_n, 1), gt_sum / max(gt_n, 1)


def evaluate_blend(
    blender: Blender,
    data: Path | None = None,
    lengths=LENGTHS,
    per_length: int = 256,
    seed: int = 0,
    methods=None,
    batch: int = 64,
) -> dict:
    """{"<method>": {"<frames>": {"l2p", "l2q", "foot_sliding"}}} plus "ground_truth" and "_meta"."""
    db = blender.db
    clips = _frames_from_folder(db, data, blender) if data else _frames_from_db(db)
    methods = list(methods or blender.methods)
    table: dict = {m: {} for m in methods}
    table["ground_truth"] = {}
    counts = {}
    for n in lengths:
        windows, truth = sample_windows(clips, n, per_length, seed)
        counts[str(n)] = len(windows)
        if not windows:
            continue
        for m in methods:
            # "pmt@rK": the pmt weights run for K iterations (the progressive schedule over K)
            base, _, r = m.partition("@r")
            iterations = int(r) if r else blender.iterations
            generated = []
            for i in range(0, len(windows), batch):
                generated += generate_transitions(base, windows[i : i + batch], blender.models, iterations)
            l2p, l2q, slide, gt_slide = _scores(db, blender.feet, windows, truth, generated)
            table[m][str(n)] = {"l2p": round(l2p, 4), "l2q": round(l2q, 4), "foot_sliding": round(slide, 4)}
            table["ground_truth"][str(n)] = {"l2p": 0.0, "l2q": 0.0, "foot_sliding": round(gt_slide, 4)}
            log.info("n=%d %s %s", n, m, table[m][str(n)])
    table["_meta"] = {
        "data": str(data) if data else "database validation split (motiondb.splits.is_validation)",
        "db_version": db.version,
        "windows_per_length": counts,
        "context_frames": CONTEXT_FRAMES,
        "target_frames": TARGET_FRAMES,
        "iterations": blender.iterations,
        "seed": seed,
    }
    return table


def summarise(table: dict) -> dict:
    """Mean L2P over 30..70 per method, the ratio to interpolation, and the ablation checks."""
    long = ("30", "45", "60", "70")
    out = {}
    for m, rows in table.items():
        if m.startswith("_") or m == "ground_truth":
            continue
        vals = [rows[n]["l2p"] for n in long if n in rows]
        out[m] = {"mean_l2p_30_70": round(float(np.mean(vals)), 4) if vals else None}
    if "interpolation" in out and "pmt" in out and out["interpolation"]["mean_l2p_30_70"]:
        out["pmt"]["ratio_to_interpolation"] = round(
            out["pmt"]["mean_l2p_30_70"] / out["interpolation"]["mean_l2p_30_70"], 3
        )
    if "pmt" in table:
        for ablation in ("pmt_no_pg", "pmt_no_pg_no_dam"):
            if ablation in table:
                out["pmt"][f"below_{ablation}_from_15"] = all(
                    table["pmt"][n]["l2p"] < table[ablation][n]["l2p"]
                    for n in ("15", "30", "45", "60", "70")
                    if n in table["pmt"]
                )
    return out
