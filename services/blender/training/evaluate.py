"""The paper's blending table (Table: motion blending ablation) on held-out data.

For every transition length n in LENGTHS, the same fixed windows [10 context][n missing][2
target] are cut from held-out clips (motiondb.splits, whole files held out: `split` picks
"validation" to tune on, the frozen "test" takes to report, "unseen_styles", or "heldout" =
all three) or from a folder of BVH files of the database's skeleton; each method fills the
missing frames and is scored against the real ones:
    l2p           mean over generated frames and joints of |p^ - p|, metres (world positions by FK)
    l2q           mean over generated frames and joints of |q^ - q|, global rotation quaternions
                  (q^ taken in the hemisphere of q)
    foot_sliding  mean horizontal foot speed (m/s) over generated frames where that foot joint
                  is on the ground (below its height threshold: ankle 0.15 m, toe 0.08 m)
Transition smoothness, on the world joint positions of [context][generated][target] plus
the one real frame after the target (the model never sees it; the seam correction continues
the target from it, as in the service), with j_k the jerk of
motioncore.metrics.mean_joint_jerk (mean over joints of |d^3 p / dt^3|, m/s^3) of the
stencil of frames k..k+3, k over the n + 3 stencils that touch a generated frame:
    pj            peak jerk (FlowMDM): max over k of j_k averaged over the windows, m/s^3
    auj           area under the jerk (FlowMDM): sum over k of |mean j_k - j_ref| / fps, m/s^2,
                  j_ref = the ground truth's mean jerk over the same stencils and windows
    seam_jerk     mean of j_k over the 6 stencils that straddle a seam (3 where the generated
                  frames meet the context, 3 where they meet the target), m/s^3
FlowMDM's own code takes, per frame, the max over joints of an L1 norm in per-frame units;
we keep the mean over joints in m/s^3, the one jerk every part of this repository reports.
A "ground_truth" row scores the captured frames the windows were cut from the same way (its
l2p and l2q are 0; its auj is the captured motion's own spread around j_ref). A method written
"pmt@rK" runs the pmt weights for K iterations (an inference-time study of progressive
generation; the trained schedule is r = 3).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from motioncore.bvh import bvh_to_motion, read_bvh
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M
from motioncore.metrics import area_under_jerk, mean_joint_jerk, peak_jerk
from motioncore.resample import resample_motion
from motioncore.rotations import quat_normalize
from motioncore.skeleton import forward_kinematics
from motiondb.database import MotionDatabase
from motiondb.splits import heldout_clip_ids
from services.blender.domain.blend import Blender
from services.blender.domain.checkpoint import skeleton_mismatch
from services.blender.domain.representation import CONTEXT_FRAMES, TARGET_FRAMES
from services.blender.domain.transitions import generate_transitions
from services.blender.domain.windows import Window, windows_at

log = logging.getLogger("storymotion.blender.eval")
LENGTHS = (5, 15, 30, 45, 60, 70)
AFTER_FRAMES = 1  # real frames after the target, for the jerk stencils across the second seam
SEAM_STENCILS = 3  # jerk stencils (4 frames each) that straddle one seam
Clip = tuple[np.ndarray, np.ndarray, np.ndarray]  # one clip's frames: rot (T, J, 4), root (T, 3), contacts (T, 4)
Generated = list[tuple[np.ndarray, np.ndarray]]  # per window the filled frames: rot (n, J, 4), root (n, 3)


class Truth(NamedTuple):
    """The real frames of a window: its missing frames, and AFTER_FRAMES after its target."""

    rot: np.ndarray  # (n, J, 4)
    root: np.ndarray  # (n, 3)
    after_rot: np.ndarray  # (AFTER_FRAMES, J, 4)
    after_root: np.ndarray  # (AFTER_FRAMES, 3)


def _frames_from_db(db: MotionDatabase, split: str = "heldout") -> list[Clip]:
    out = []
    for cid in heldout_clip_ids(db.clips, split):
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
) -> list[Clip]:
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


def sample_windows(clips: Sequence[Clip], nmissing: int, count: int, seed: int) -> tuple[list[Window], list[Truth]]:
    """Up to `count` windows (and their real frames), fixed by `seed` and n."""
    need = CONTEXT_FRAMES + nmissing + TARGET_FRAMES + AFTER_FRAMES
    starts = [(i, s) for i, (rot, _, _) in enumerate(clips) for s in range(0, len(rot) - need + 1, 5)]
    if not starts:
        return [], []
    rng = np.random.default_rng(seed + nmissing)
    picks = rng.choice(len(starts), size=min(count, len(starts)), replace=False)
    windows, truth = [], []
    for p in sorted(picks):
        i, s = starts[int(p)]
        (window,), ((t_rot, t_root, _),) = windows_at(*clips[i], [s], nmissing)
        after = slice(s + need - AFTER_FRAMES, s + need)
        a_rot, a_root = clips[i][0][after], clips[i][1][after]
        # the service's windows carry the target clip's next real frame too (for the seams)
        windows.append(replace(window, after_rot=a_rot, after_root=a_root))
        truth.append(Truth(t_rot, t_root, a_rot, a_root))
    return windows, truth


def _jerk_curves(
    db: MotionDatabase, windows: Sequence[Window], truth: Sequence[Truth], generated: Generated
) -> tuple[np.ndarray, np.ndarray]:
    """Per window the mean-joint jerk (m/s^3) of the n + 3 stencils touching a generated frame:
    (generated (W, n + 3), ground truth (W, n + 3)). Windows share n, so one FK call each."""
    n = windows[0].nmissing
    first = CONTEXT_FRAMES - 3  # first stencil that reaches a generated frame

    def positions(middle: Generated) -> np.ndarray:  # (W, L, J, 3)
        rot = np.stack(
            [
                np.concatenate([w.context_rot, m[0], w.target_rot, t.after_rot])
                for w, m, t in zip(windows, middle, truth, strict=True)
            ]
        )
        root = np.stack(
            [
                np.concatenate([w.context_root, m[1], w.target_root, t.after_root])
                for w, m, t in zip(windows, middle, truth, strict=True)
            ]
        )
        p, _ = forward_kinematics(db.skeleton, rot.reshape(-1, *rot.shape[2:]), root.reshape(-1, 3))
        return p.reshape(*rot.shape[:2], *p.shape[1:])

    span = slice(first, first + n + 3)
    gen = mean_joint_jerk(positions([(g[0], g[1]) for g in generated]), db.fps)[:, span]
    real = mean_joint_jerk(positions([(t.rot, t.root) for t in truth]), db.fps)[:, span]
    return gen, real


def _smoothness(curves: np.ndarray, reference: float, fps: float) -> dict:
    """{"pj", "auj", "seam_jerk"} of per-window jerk curves (W, n + 3) (module docstring)."""
    mean_curve = curves.mean(axis=0)
    seams = np.r_[0:SEAM_STENCILS, curves.shape[1] - SEAM_STENCILS : curves.shape[1]]
    return {
        "pj": round(peak_jerk(mean_curve), 1),
        "auj": round(area_under_jerk(mean_curve, reference, fps), 2),
        "seam_jerk": round(float(curves[:, seams].mean()), 1),
    }


def _scores(
    db: MotionDatabase, feet: Sequence[int], windows: Sequence[Window], truth: Sequence[Truth], generated: Generated
) -> tuple[float, float, float, float]:
    """(l2p, l2q, foot_sliding, ground-truth foot_sliding) over a set of windows."""
    thresholds = np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2)
    l2p, l2q, slide_sum, slide_n, gt_sum, gt_n = [], [], 0.0, 0, 0.0, 0
    for w, (t_rot, t_root, _, _), (g_rot, g_root) in zip(windows, truth, generated, strict=True):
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
    lengths: Iterable[int] = LENGTHS,
    per_length: int = 256,
    seed: int = 0,
    methods: Iterable[str] | None = None,
    batch: int = 64,
    split: str = "heldout",
) -> dict:
    """{"<method>": {"<frames>": {"l2p", "l2q", "foot_sliding", "pj", "auj", "seam_jerk"}}} plus
    "ground_truth" and "_meta". split: the held-out clips to cut windows from (without data)."""
    db = blender.db
    clips = _frames_from_folder(db, data, blender) if data else _frames_from_db(db, split)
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
            gen_jerk, real_jerk = _jerk_curves(db, windows, truth, generated)
            reference = float(real_jerk.mean())
            table[m][str(n)] = {
                "l2p": round(l2p, 4),
                "l2q": round(l2q, 4),
                "foot_sliding": round(slide, 4),
                **_smoothness(gen_jerk, reference, db.fps),
            }
            table["ground_truth"][str(n)] = {
                "l2p": 0.0,
                "l2q": 0.0,
                "foot_sliding": round(gt_slide, 4),
                **_smoothness(real_jerk, reference, db.fps),
            }
            log.info("n=%d %s %s", n, m, table[m][str(n)])
    table["_meta"] = {
        "data": str(data) if data else f"database held-out clips, split {split!r} (motiondb.splits.heldout_split)",
        "db_version": db.version,
        "windows_per_length": counts,
        "context_frames": CONTEXT_FRAMES,
        "target_frames": TARGET_FRAMES,
        "after_frames_scored": AFTER_FRAMES,
        "iterations": blender.iterations,
        "seed": seed,
    }
    return table


def summarise(table: dict) -> dict:
    """Mean L2P over 30..70 per method, the ratio to interpolation, seam jerk over the ground
    truth's per length, and the ablation checks."""
    long = ("30", "45", "60", "70")
    out: dict[str, dict] = {}  # per method a JSON row: numbers, None, nested ratios
    for m, rows in table.items():
        if m.startswith("_") or m == "ground_truth":
            continue
        vals = [rows[n]["l2p"] for n in long if n in rows]
        out[m] = {"mean_l2p_30_70": round(float(np.mean(vals)), 4) if vals else None}
    pmt_l2p = out.get("pmt", {}).get("mean_l2p_30_70")
    interpolation_l2p = out.get("interpolation", {}).get("mean_l2p_30_70")
    if pmt_l2p is not None and interpolation_l2p:  # None: no window of 30..70 frames
        out["pmt"]["ratio_to_interpolation"] = round(pmt_l2p / interpolation_l2p, 3)
    truth = table.get("ground_truth", {})
    for m in out:
        ratios = {
            n: round(row["seam_jerk"] / truth[n]["seam_jerk"], 2)
            for n, row in table[m].items()
            if "seam_jerk" in row and truth.get(n, {}).get("seam_jerk")
        }
        if ratios:
            out[m]["seam_jerk_to_ground_truth"] = ratios
    if "pmt" in table:
        for ablation in ("pmt_no_pg", "pmt_no_pg_no_dam"):
            if ablation in table:
                out["pmt"][f"below_{ablation}_from_15"] = all(
                    table["pmt"][n]["l2p"] < table[ablation][n]["l2p"]
                    for n in ("15", "30", "45", "60", "70")
                    if n in table["pmt"]
                )
    return out
