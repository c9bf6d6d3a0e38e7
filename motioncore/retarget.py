"""Retargeting: a motion of one skeleton played by another rig (its names, proportions, rest pose).

Retargeting works in world space, joint by joint, through one shared reference pose:
  1. Both rigs (motioncore.rig.Rig) are brought to the canonical T-pose
     (motioncore.canonical_pose): facing +Z, column up, arms out, legs down, each bone turned
     by the smallest rotation from where it was. An A-pose rest and a T-pose rest reach the
     same pose.
  2. A mapped target joint gets the source joint's world rotation change from the T-pose:
        G_t(t) = G_s(t) * inv(T_s) * T_t          (T: global rotations of the canonical pose)
     so a bone points where the source's bone points, whatever the rest pose or bone axes.
     Joints found by role and chain (motioncore.body) are mapped; spines of different lengths
     map by their fraction of the chain. Unmapped target joints keep their T-pose rotation
     relative to their parent.
  3. The hips keep the source's ground path (the plan's: the same places, the same arrival),
     at the target's own height: s = target leg length / source leg length (thigh + shin), and
     the hips' height over the planted ankle is s times the source's. The target's planted
     ankle is higher than the source's by what its ankle stands higher over its toe in the rest
     pose (the feet flat), so the toes rest at the same height.
  4. Two-bone leg IK (motioncore.leg_ik) puts every target ankle, its height over the planted
     height s times the source's, with the foot's world rotation kept: a foot that is down
     (within FOOT_DOWN_M of the floor) on the source's footprint, so a planted foot stays
     planted, and the stride (fixed by the path and the timing) is the target legs' to reach:
     longer legs bend more, shorter ones swing wider; a lifted foot (FOOT_UP_M up) where the
     pose's shape puts it, its ground offset from the hips s times the source's (a kick
     reaches as far as the leg does); a smoothstep between. Where a shorter leg cannot reach
     its footprint from the hips' height, the hips sink just enough (an eased ramp of the
     shortfall, frame by frame, so chunks still retarget on their own).
Quaternions (w, x, y, z); metres; Y up. Nothing is mutated in place.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from motioncore.body import Body, find_body, joint_path
from motioncore.canonical_pose import canonical_pose
from motioncore.character import UP
from motioncore.leg_ik import two_bone_ik
from motioncore.rig import Rig
from motioncore.rotations import quat_conjugate, quat_identity, quat_mul, quat_normalize, quat_rotate
from motioncore.skeleton import globals_to_locals


def _map_chain(target: tuple[int, ...], source: tuple[int, ...]) -> list[tuple[int, int]]:
    """(target joint, source joint) for chains of different lengths, by fraction of the chain."""
    if not target or not source:
        return []
    if len(target) == 1:
        return [(target[0], source[-1])]
    return [(t, source[round(k * (len(source) - 1) / (len(target) - 1))]) for k, t in enumerate(target)]


def joint_pairs(target: Body, source: Body) -> list[tuple[int, int]]:
    """(target joint, source joint) of every role both bodies have."""
    pairs = [(target.hips, source.hips), *_map_chain(target.spine, source.spine),
             *_map_chain(target.neck, source.neck)]
    if target.head is not None and source.head is not None:
        pairs.append((target.head, source.head))
    for t, s in zip(target.arms + target.legs, source.arms + source.legs, strict=True):
        for a, b in ((t.root, s.root), (t.upper, s.upper), (t.lower, s.lower), (t.end, s.end), (t.tip, s.tip)):
            if a is not None and b is not None:
                pairs.append((a, b))
    return pairs


@dataclass(frozen=True)
class Retargeter:
    """Everything a retarget needs, computed once per (source, target) pair (build_retargeter)."""

    source: Rig
    target: Rig
    source_body: Body
    target_body: Body
    mapped: np.ndarray  # (J_t,) source joint of each target joint, -1 where unmapped
    correction: np.ndarray  # (J_t, 4) inv(T_s[m]) * T_t[j] for mapped joints
    tpose_local: np.ndarray  # (J_t, 4) the target's canonical T-pose, local
    tpose_global: np.ndarray  # (J_t, 4) ... and global
    scale: float  # target leg length / source leg length
    source_ankle_m: float  # planted ankle height of the source, metres
    target_ankle_m: float  # planted ankle height of the target, metres
    toe_m: float  # planted toe height of both, metres
    hips_chain: tuple[int, ...]  # target joints from below joint 0 down to the hips (empty: hips = root)
    ik: bool  # both target legs are hip -> knee -> ankle chains leg IK can solve

    def root_path(self, hips_positions: np.ndarray) -> np.ndarray:
        """Target hips positions (..., 3) for source hips positions (..., 3) (step 3): the same
        ground point, the height scaled over the planted ankle."""
        return self._lift(hips_positions)

    def ankle_targets(self, ankles: np.ndarray, toes: np.ndarray, hips: np.ndarray) -> np.ndarray:
        """Target ankle positions (T, L, 3) for source ankles and toes (T, L, 3) and hips (T, 3)
        (step 4): a foot that is down keeps its footprint; a lifted one takes the pose's shape,
        its ground offset from the hips s times the source's (a kick reaches as far as the leg
        does), faded between by footprint_weight of the foot's lift over its planted height."""
        ankles = np.asarray(ankles, dtype=np.float64)
        lift = np.minimum(ankles[..., 1] - self.source_ankle_m, np.asarray(toes, dtype=np.float64)[..., 1] - self.toe_m)
        w = footprint_weight(lift)[..., None]
        hips_xz = np.asarray(hips, dtype=np.float64)[..., None, [0, 2]]
        out = self._lift(ankles)
        ground = ankles[..., [0, 2]]
        out[..., [0, 2]] = w * ground + (1.0 - w) * (hips_xz + self.scale * (ground - hips_xz))
        return out

    def _lift(self, points: np.ndarray) -> np.ndarray:
        out = np.array(points, dtype=np.float64)
        out[..., 1] = self.target_ankle_m + self.scale * (out[..., 1] - self.source_ankle_m)
        return out


# A foot whose lowest joint is within FOOT_DOWN_M of its planted height keeps its footprint;
# one FOOT_UP_M over it is placed by the pose's shape (Retargeter.ankle_targets).
FOOT_DOWN_M = 0.05
FOOT_UP_M = 0.15


def footprint_weight(lift_m: np.ndarray) -> np.ndarray:
    """(...) weight of the footprint for a foot's lift (...) metres over its planted height:
    1 up to FOOT_DOWN_M, 0 from FOOT_UP_M, a smoothstep between (no kink)."""
    x = np.clip((np.asarray(lift_m, dtype=np.float64) - FOOT_DOWN_M) / (FOOT_UP_M - FOOT_DOWN_M), 0.0, 1.0)
    return 1.0 - x * x * (3.0 - 2.0 * x)


# The hips sink where a leg (thigh + shin) cannot reach its footprint; a shortfall is eased in
# over its first 2 * SINK_EASE_M (no kink in the hips' height; a leg that reaches is untouched,
# one that falls short misses its target by at most SINK_EASE_M, the IK's clamp).
SINK_EASE_M = 0.005


def hips_sink(thighs: np.ndarray, targets: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """How far (T,) metres the hips sink so that every leg reaches its ankle target.

    thighs, targets: (T, L, 3) world positions of the thigh joints and the ankle targets;
    lengths: (L,) thigh + shin of each leg. A leg needs the thigh at most
    sqrt(length^2 - horizontal^2) above its target; the worst shortfall x over the legs, eased:
    0 for x <= 0, x^2 / (4 w) up to 2 w, x - w beyond (continuous with its slope; w = SINK_EASE_M)."""
    reach = np.asarray(lengths, dtype=np.float64)
    d = np.asarray(thighs, dtype=np.float64) - np.asarray(targets, dtype=np.float64)
    across = np.minimum(np.hypot(d[..., 0], d[..., 2]), 0.999 * reach)
    worst = (d[..., 1] - np.sqrt(reach**2 - across**2)).max(axis=-1)  # > 0 where a leg falls short
    w = SINK_EASE_M
    return np.where(worst >= 2 * w, worst - w, np.where(worst <= 0.0, 0.0, worst**2 / (4.0 * w)))


def _planted_heights(rig: Rig, body: Body, foot_rest_m: np.ndarray | None) -> tuple[float, float]:
    """(ankle, toe) planted heights, metres: measured ones (foot_rest_m: left ankle, left toe,
    right ankle, right toe) or, from the rest pose, the ankle's height over the toe plus the toe
    joint at 2.5 cm (the foot flat on the floor)."""
    if foot_rest_m is not None:
        r = np.asarray(foot_rest_m, dtype=np.float64)
        return float((r[0] + r[2]) / 2), float((r[1] + r[3]) / 2)
    ankle, toe = _ankle_over_toe(rig, body), 0.025
    return toe + ankle, toe


def _ankle_over_toe(rig: Rig, body: Body) -> float:
    positions, _ = rig.rest_pose()
    drops = [positions[leg.end, 1] - positions[leg.tip, 1] for leg in body.legs if leg.tip is not None]
    return float(np.mean(drops)) if drops else 0.08


def build_retargeter(
    source: Rig,
    target: Rig,
    *,
    target_joint_map: Mapping[str, str] | None = None,
    source_foot_rest_m: np.ndarray | None = None,
) -> Retargeter:
    """A Retargeter from `source` (whose rest pose is its canonical T-pose, as the database's
    rig: tpose_rig) onto `target` (any upright rest pose: T, A, ...).

    target_joint_map: role -> target joint name, overriding name detection.
    source_foot_rest_m: (4,) planted heights of the source's left ankle, left toe, right ankle,
    right toe (the database's, motioncore.metrics.foot_rest_heights); default from the rest pose.
    """
    sbody = find_body(source.skeleton)
    tbody = find_body(target.skeleton, target_joint_map)
    s_glob = canonical_pose(source.skeleton, sbody, source.rest_rotations, source.rest_root)
    t_glob = canonical_pose(target.skeleton, tbody, target.rest_rotations, target.rest_root)
    jt = target.skeleton.njoints
    mapped = np.full(jt, -1)
    correction = quat_identity((jt,))
    for t, s in joint_pairs(tbody, sbody):
        mapped[t] = s
        correction[t] = quat_mul(quat_conjugate(s_glob[s]), t_glob[t])
    s_pos, _ = source.rest_pose()
    t_pos, _ = target.rest_pose()
    scale = tbody.leg_length(t_pos) / max(sbody.leg_length(s_pos), 1e-9)
    s_ankle, s_toe = _planted_heights(source, sbody, source_foot_rest_m)
    tips = all(leg.tip is not None for leg in sbody.legs + tbody.legs)
    # the target's ankle over its flat foot's toe as much higher than the source's as its rest pose says
    t_ankle = s_ankle + _ankle_over_toe(target, tbody) - _ankle_over_toe(source, sbody) if tips else s_ankle * scale
    hips_chain = tuple(reversed(joint_path(target.skeleton, 0, tbody.hips))) if tbody.hips != 0 else ()
    sk = target.skeleton
    ik = all(sk.parents[leg.end] == leg.lower and sk.parents[leg.lower] == leg.upper and sk.parents[leg.upper] >= 0
             for leg in tbody.legs) and tips
    return Retargeter(source, target, sbody, tbody, mapped, quat_normalize(correction),
                      globals_to_locals(target.skeleton, t_glob), t_glob, float(scale), s_ankle, t_ankle, s_toe,
                      hips_chain, ik)


def _levels(parents: tuple[int, ...], joints: list[int] | None = None) -> list[np.ndarray]:
    """`joints` (default: all but the root) grouped by depth, shallowest first: the joints of one
    level have their parents in earlier levels, so FK takes one batched step per level (a
    handful of array operations instead of a few per joint: streams retarget 30 frames at once)."""
    depth = [0] * len(parents)
    for j, p in enumerate(parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    joints = list(range(1, len(parents))) if joints is None else joints
    return [np.array([j for j in joints if depth[j] == d]) for d in sorted({depth[j] for j in joints})]


def _fk_levels(parents: np.ndarray, levels: list[np.ndarray], offsets: np.ndarray, glob: np.ndarray,
               root: np.ndarray, local: np.ndarray | None = None) -> np.ndarray:
    """World positions (T, J, 3) level by level; with `local` (T, J, 4) the global rotations
    `glob` (T, J, 4) are filled in on the way (glob[:, 0] must hold the root's), else read."""
    positions = np.empty(glob.shape[:-1] + (3,))
    positions[:, 0] = root
    for js in levels:
        ps = parents[js]
        if local is not None:
            glob[:, js] = quat_mul(glob[:, ps], local[:, js])
        positions[:, js] = positions[:, ps] + quat_rotate(glob[:, ps], offsets[js])
    return positions


def _hemisphere(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.where(np.sum(q * ref, axis=-1, keepdims=True) < 0, -q, q)


def retarget(rt: Retargeter, rotations: np.ndarray, root_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The source motion (rotations (T, J_s, 4) local, root_positions (T, 3) metres) on the target
    rig: (rotations (T, J_t, 4) local, root_positions (T, 3) metres). Frame by frame (no state),
    so chunks of a stream retarget on their own."""
    rotations = quat_normalize(np.asarray(rotations, dtype=np.float64))
    root_positions = np.asarray(root_positions, dtype=np.float64)
    nframes = rotations.shape[0]
    ssk, tsk = rt.source.skeleton, rt.target.skeleton
    sparents, tparents = np.asarray(ssk.parents), np.asarray(tsk.parents)
    glob = np.empty_like(rotations)
    glob[:, 0] = rotations[:, 0]
    positions = _fk_levels(sparents, _levels(ssk.parents), np.asarray(ssk.offsets, dtype=np.float64), glob,
                           root_positions, rotations)
    tglob = np.empty((nframes, tsk.njoints, 4))
    mapped = np.flatnonzero(rt.mapped >= 0)
    tglob[:, mapped] = quat_mul(glob[:, rt.mapped[mapped]], rt.correction[mapped])
    unmapped = [j for j in range(tsk.njoints) if rt.mapped[j] < 0]
    if 0 in unmapped:
        tglob[:, 0] = rt.tpose_global[0]
    for js in _levels(tsk.parents, [j for j in unmapped if j != 0]):
        tglob[:, js] = quat_mul(tglob[:, tparents[js]], rt.tpose_local[js])
    local = np.empty_like(tglob)
    local[:, 0] = tglob[:, 0]
    local[:, 1:] = quat_mul(quat_conjugate(tglob[:, tparents[1:]]), tglob[:, 1:])
    local = quat_normalize(local)
    offsets = np.asarray(tsk.offsets, dtype=np.float64)
    root = rt.root_path(positions[:, rt.source_body.hips])
    for j in rt.hips_chain:  # a root above the hips: it moves so that the hips land on their path
        root -= quat_rotate(tglob[:, tsk.parents[j]], offsets[j])
    if rt.ik and nframes:
        # two-bone IK of both legs at once (motioncore.leg_ik.two_bone_ik), on the target's own FK
        legs_s, legs_t = rt.source_body.legs, rt.target_body.legs
        ankles = positions[:, [leg.end for leg in legs_s]]
        toes = positions[:, [leg.tip for leg in legs_s if leg.tip is not None]]  # (rt.ik: both have one)
        poles = toes - ankles
        poles[..., 1] = 0.0  # a straight knee bends toward the toes
        tpos = _fk_levels(tparents, _levels(tsk.parents), offsets, tglob, root)
        hips, knees, feet = ([getattr(leg, part) for leg in legs_t] for part in ("upper", "lower", "end"))
        targets = rt.ankle_targets(ankles, toes, positions[:, rt.source_body.hips])
        lengths = np.array([np.linalg.norm(offsets[k]) + np.linalg.norm(offsets[f]) for k, f in zip(knees, feet,
                                                                                                   strict=True)])
        sink = hips_sink(tpos[:, hips], targets, lengths)
        root = root.copy()
        root[:, 1] -= sink
        tpos = tpos - (sink[:, None, None] * UP)
        solved = two_bone_ik(tpos[:, hips], tpos[:, knees], tpos[:, feet], targets,
                             tglob[:, tparents[hips]], tglob[:, hips], tglob[:, knees], poles)
        local[:, hips] = _hemisphere(solved.hip_local, local[:, hips])
        local[:, knees] = _hemisphere(solved.knee_local, local[:, knees])
        ankle_local = quat_normalize(quat_mul(quat_conjugate(solved.knee_global), tglob[:, feet]))  # the foot's
        local[:, feet] = _hemisphere(ankle_local, local[:, feet])  # world rotation kept
    return local, root
