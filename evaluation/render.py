"""Running one plan through match -> blend and keeping what the metrics need."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.stages import EvalStages
from motioncore.skeleton import joint_positions
from proto.v1.blend import BlendSegment
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick, StartPose


@dataclass(frozen=True)
class Rendered:
    plan: Plan
    picks: list[Pick]
    root_positions: np.ndarray  # (T, 3) metres, the hip
    rotations: np.ndarray  # (T, J, 4) local quaternions
    positions: np.ndarray  # (T, J, 3) world joint positions, metres
    segment_ids: np.ndarray  # (T,) plan segment per frame
    pick_starts: np.ndarray  # (P,) output frame where each pick starts
    pick_ids: np.ndarray  # (T,) index into picks per frame

    @property
    def nframes(self) -> int:
        return int(self.root_positions.shape[0])


def render_plan(
    stages: EvalStages,
    plan: Plan,
    *,
    seed: int,
    start: StartPose | None = None,
    method: str = "pmt",
    transition_frames: int = 10,
) -> Rendered:
    picks = list(stages.matcher.match_plan(plan, seed=seed, start=start))  # type: ignore[attr-defined]
    segments = [BlendSegment(clip=p.clip, segment_index=p.segment_index) for p in picks]
    chunks = list(stages.blender.blend_stream(segments, method=method, transition_frames=transition_frames))  # type: ignore[attr-defined]
    root = np.concatenate([c.root_positions for c in chunks]).astype(float)
    rotations = np.concatenate([c.rotations for c in chunks]).astype(float)
    segment_ids = np.concatenate([c.segment_ids for c in chunks])
    positions = joint_positions(stages.db.skeleton, rotations, root)
    starts = np.array([p.output_start_frame for p in picks], dtype=int)
    pick_ids = np.repeat(np.arange(len(picks)), [p.clip.stop - p.clip.start for p in picks])[: root.shape[0]]
    return Rendered(plan, picks, root, rotations, positions, segment_ids, starts, pick_ids)
