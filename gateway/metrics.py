"""Quality metrics of a generated result, accumulated chunk by chunk on the 30 fps frames and
measured on the skeleton that is delivered (the request's rig: `Delivered.retargeted`).

The definitions are the motion core's (motioncore.metrics, shared with retrieval's eval):
- trajectory error (paper Sec. 4.1): mean ground distance between the plan position S(t) and
  the hip at t, metres;
- foot sliding: mean horizontal foot speed while in contact (motioncore.contacts), m/s;
- physics error: foot floating plus penetration, the mean |lowest foot joint height above its
  rest height|, metres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts, foot_sliding
from motioncore.metrics import foot_rest_heights, physics_error, trajectory_error
from motioncore.schedule import schedule_positions
from motioncore.skeleton import Skeleton, joint_positions
from proto.v1.frames import FrameChunk
from proto.v1.gateway import Metrics
from proto.v1.plan import Plan

if TYPE_CHECKING:
    from motioncore.retarget import Retargeter


def plan_positions(plan: Plan, times_s: np.ndarray) -> np.ndarray:
    """S(t) for times (T,) seconds -> (T, 2) ground points (x, z), metres (motioncore.schedule);
    a plan without segments stands at its start position."""
    times_s = np.asarray(times_s, dtype=np.float64)
    segs = plan.segments
    if not segs:
        return np.tile(np.asarray(plan.start_position, dtype=np.float64), (len(times_s), 1))
    return schedule_positions([s.start_s for s in segs], [s.path for s in segs],
                              [s.kind == "action" for s in segs], plan.fps, times_s)


def chain_positions(
    skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray, joints: list[int]
) -> np.ndarray:
    """World positions (T, len(joints), 3) of some joints (motioncore.skeleton.joint_positions)."""
    return joint_positions(skeleton, rotations, root_positions, joints)


@dataclass(frozen=True)
class Delivered:
    """The skeleton a result's frames are measured on: the database's, or the request's rig
    with the function that puts database frames on it."""

    skeleton: Skeleton
    feet: tuple[int, ...]  # (left ankle, left toe, right ankle, right toe)
    rest_heights_m: np.ndarray  # (len(feet),) planted heights, metres
    hips: int = 0
    contact_raise_m: float | np.ndarray = 0.0  # (len(feet),) how much higher each planted foot joint
    # stands than the database's (the contact height thresholds rise by it)
    retarget: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    # (rotations (T, J_db, 4), root (T, 3)) -> the same frames on `skeleton`

    @staticmethod
    def retargeted(rt: Retargeter) -> Delivered:
        """The rig of a retargeter: its feet, their planted heights (the retargeter's), its hips."""
        from motioncore.retarget import retarget

        legs = rt.target_body.legs
        feet = tuple(j for leg in legs for j in (leg.end, leg.tip if leg.tip is not None else leg.end))
        rest = np.array([rt.target_ankle_m, rt.toe_m] * len(legs))
        raised = np.array([rt.target_ankle_m - rt.source_ankle_m, 0.0] * len(legs))
        return Delivered(rt.target.skeleton, feet, rest, rt.target_body.hips, raised, lambda r, p: retarget(rt, r, p))


class MetricsAccumulator:
    """Collects the 30 fps frames (database skeleton); `result()` and `hip_xz()` at the end
    measure them on the delivered skeleton (retargeted there in one call, if it is a rig)."""

    def __init__(
        self,
        skeleton: Skeleton,
        feet: tuple[int, ...],
        plan: Plan,
        rest_heights_m: np.ndarray,
        nframes: int | None,
        fps: float = CANONICAL_FPS,
        delivered: Delivered | None = None,
    ) -> None:
        self.delivered = delivered if delivered is not None else Delivered(
            skeleton, tuple(feet), np.asarray(rest_heights_m, dtype=np.float64), _hips_joint(skeleton))
        self.plan = plan
        self.fps = fps
        self.nframes = nframes  # frames that count (the rest are trimmed from the output); None: all
        self._kept: list[np.ndarray] = []  # per chunk: rotations (a rig), else hips and feet positions
        self._roots: list[np.ndarray] = []
        self._count = 0
        self._measured: tuple[np.ndarray, np.ndarray] | None = None

    def push(self, chunk: FrameChunk) -> None:
        take = chunk.nframes if self.nframes is None else min(chunk.nframes, self.nframes - self._count)
        if take <= 0:
            return
        rotations, root = np.asarray(chunk.rotations[:take]), np.asarray(chunk.root_positions[:take])
        if self.delivered.retarget is None:  # measured now: only the hips and feet are kept
            d = self.delivered
            joints = chain_positions(d.skeleton, rotations, root, [d.hips, *d.feet])
            self._kept.append(joints)
        else:  # a rig: kept whole, retargeted at the end in one call (a retarget costs mostly per call)
            self._kept.append(rotations)
            self._roots.append(root)
        self._count += take
        self._measured = None

    def _measure(self) -> tuple[np.ndarray, np.ndarray]:
        """(hips (T, 3), feet (T, F, 3)) world positions on the delivered skeleton."""
        if self._measured is None:
            d = self.delivered
            if d.retarget is None:
                joints = np.concatenate(self._kept).astype(np.float64)
            else:
                rotations, root = d.retarget(np.concatenate(self._kept).astype(np.float64),
                                             np.concatenate(self._roots).astype(np.float64))
                joints = chain_positions(d.skeleton, rotations, root, [d.hips, *d.feet])
            self._measured = joints[:, 0], joints[:, 1:]
        return self._measured

    def hip_xz(self) -> np.ndarray:
        """(T, 2) ground positions of the delivered skeleton's hips over the frames pushed so far."""
        if not self._kept:
            return np.zeros((0, 2))
        return self._measure()[0][:, [0, 2]]

    def result(self) -> Metrics:
        if not self._kept:
            return Metrics(trajectory_error_m=0.0, foot_sliding_mps=0.0, physics_error_m=0.0)
        hips, feet = self._measure()
        rest = self.delivered.rest_heights_m
        times = np.arange(len(hips)) / self.fps
        target = plan_positions(self.plan, times)
        trajectory = trajectory_error(target, hips[:, [0, 2]])
        thresholds = np.asarray([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * (len(rest) // 2))
        contacts = foot_contacts(feet, self.fps, thresholds + self.delivered.contact_raise_m)
        sliding = foot_sliding(feet, contacts, self.fps)
        physics = physics_error(feet[..., 1], rest)["physics_error_m"]
        return Metrics(
            trajectory_error_m=round(trajectory, 6),
            foot_sliding_mps=round(float(sliding), 6),
            physics_error_m=round(physics, 6),
        )


_HIPS: dict[int, tuple[Skeleton, int]] = {}  # id(skeleton) -> (skeleton, hips): found once per skeleton


def _hips_joint(skeleton: Skeleton) -> int:
    """The hips of a humanoid skeleton (the root for a stand-in one)."""
    from motioncore.body import find_body
    from motioncore.rig import RetargetError

    known = _HIPS.get(id(skeleton))
    if known is not None and known[0] is skeleton:
        return known[1]
    try:
        hips = find_body(skeleton).hips
    except (RetargetError, ValueError):
        hips = 0
    if len(_HIPS) > 64:
        _HIPS.clear()
    _HIPS[id(skeleton)] = (skeleton, hips)
    return hips


def rest_foot_heights(
    db_positions: np.ndarray, db_contacts: np.ndarray, feet: tuple[int, ...], stride: int = 97
) -> np.ndarray:
    """(K,) rest heights of the foot joints over (a strided sample of) the database, metres."""
    heights = np.asarray(db_positions[::stride][:, list(feet), 1], dtype=np.float64)  # (N', K)
    return foot_rest_heights(heights, np.asarray(db_contacts[::stride]))
