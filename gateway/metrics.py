"""Quality metrics of a generated result, accumulated chunk by chunk on the 30 fps frames.

The definitions are the motion core's (motioncore.metrics, shared with retrieval's eval):
- trajectory error (paper Sec. 4.1): mean ground distance between the plan position S(t) and
  the hip at t, metres;
- foot sliding: mean horizontal foot speed while in contact (motioncore.contacts), m/s;
- physics error: foot floating plus penetration, the mean |lowest foot joint height above its
  rest height|, metres.
"""

from __future__ import annotations

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts, foot_sliding
from motioncore.metrics import foot_rest_heights, physics_error, trajectory_error
from motioncore.skeleton import Skeleton, joint_positions
from proto.v1.frames import FrameChunk
from proto.v1.gateway import Metrics
from proto.v1.plan import Plan


def plan_positions(plan: Plan, times_s: np.ndarray) -> np.ndarray:
    """S(t) for times (T,) seconds -> (T, 2) ground points (x, z), metres (proto/v1/plan.py rule)."""
    times_s = np.asarray(times_s, dtype=np.float64)
    out = np.tile(np.asarray(plan.start_position, dtype=np.float64), (len(times_s), 1))
    if not plan.segments:
        return out
    starts = np.asarray([s.start_s for s in plan.segments])
    idx = np.clip(np.searchsorted(starts, times_s, side="right") - 1, 0, len(plan.segments) - 1)
    for i in np.unique(idx):
        seg = plan.segments[int(i)]
        mask = idx == i
        path = np.asarray(seg.path, dtype=np.float64).reshape(-1, 2)
        if seg.kind == "action" or len(path) == 1:
            out[mask] = path[0]
            continue
        f = (times_s[mask] - seg.start_s) * plan.fps
        f = np.clip(f, 0, len(path) - 1)
        f0 = np.floor(f).astype(int)
        f1 = np.minimum(f0 + 1, len(path) - 1)
        w = (f - f0)[:, None]
        out[mask] = (1 - w) * path[f0] + w * path[f1]
    return out


def chain_positions(
    skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray, joints: list[int]
) -> np.ndarray:
    """World positions (T, len(joints), 3) of some joints (motioncore.skeleton.joint_positions)."""
    return joint_positions(skeleton, rotations, root_positions, joints)


class MetricsAccumulator:
    """Collects the hip and foot trajectories of the 30 fps frames; `result()` at the end."""

    def __init__(
        self,
        skeleton: Skeleton,
        feet: tuple[int, ...],
        plan: Plan,
        rest_heights_m: np.ndarray,
        nframes: int | None,
        fps: float = CANONICAL_FPS,
    ) -> None:
        self.skeleton = skeleton
        self.feet = list(feet)
        self.plan = plan
        self.fps = fps
        self.nframes = nframes  # frames that count (the rest are trimmed from the output); None: all
        self.rest_heights_m = np.asarray(rest_heights_m, dtype=np.float64)
        self._roots: list[np.ndarray] = []
        self._feet: list[np.ndarray] = []
        self._count = 0

    def push(self, chunk: FrameChunk) -> None:
        take = chunk.nframes if self.nframes is None else min(chunk.nframes, self.nframes - self._count)
        if take <= 0:
            return
        self._roots.append(np.asarray(chunk.root_positions[:take], np.float64))
        self._feet.append(
            chain_positions(self.skeleton, chunk.rotations[:take], chunk.root_positions[:take], self.feet)
        )
        self._count += take

    def hip_xz(self) -> np.ndarray:
        """(T, 2) ground positions of the hip over the frames pushed so far."""
        if not self._roots:
            return np.zeros((0, 2))
        return np.concatenate(self._roots)[:, [0, 2]]

    def result(self) -> Metrics:
        if not self._roots:
            return Metrics(trajectory_error_m=0.0, foot_sliding_mps=0.0, physics_error_m=0.0)
        roots = np.concatenate(self._roots)
        feet = np.concatenate(self._feet)
        times = np.arange(len(roots)) / self.fps
        target = plan_positions(self.plan, times)
        trajectory = trajectory_error(target, roots[:, [0, 2]])
        thresholds = np.asarray([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * (len(self.feet) // 2))
        contacts = foot_contacts(feet, self.fps, thresholds)
        sliding = foot_sliding(feet, contacts, self.fps)
        physics = physics_error(feet[..., 1], self.rest_heights_m)["physics_error_m"]
        return Metrics(
            trajectory_error_m=round(trajectory, 6),
            foot_sliding_mps=round(float(sliding), 6),
            physics_error_m=round(physics, 6),
        )


def rest_foot_heights(
    db_positions: np.ndarray, db_contacts: np.ndarray, feet: tuple[int, ...], stride: int = 97
) -> np.ndarray:
    """(K,) rest heights of the foot joints over (a strided sample of) the database, metres."""
    heights = np.asarray(db_positions[::stride][:, list(feet), 1], dtype=np.float64)  # (N', K)
    return foot_rest_heights(heights, np.asarray(db_contacts[::stride]))
