"""One generation through the production pipeline, kept as the arrays the metrics need.

`render` starts the request on the evaluation's `Pipeline` (its public `start`, as the
gateway's routes do) and reads back what a client gets: the picks, the frames and the `done`
message. A story is planned by the pipeline itself (its request check and its scheduler); the
paper's paths are plans already, so they are handed in with `plan` and the request carries
only the generation options.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.stages import EvalStages
from motioncore import CANONICAL_FPS
from motioncore.skeleton import joint_positions
from proto.v1.frames import FrameChunk
from proto.v1.gateway import DoneMessage, GenerateRequest
from proto.v1.plan import Plan, Scene
from proto.v1.retrieval import Pick, StartPose

FPS = CANONICAL_FPS  # the pipeline's native rate: one output frame per database frame, so picks index frames
PLAN_STORY = "(a plan given by the evaluation)"  # the request's story when the plan is handed in (not read)


@dataclass(frozen=True)
class Rendered:
    planned: Plan  # the plan as the scheduler (or the evaluation) made it
    plan: Plan  # the plan on the generated clock (the done message's)
    picks: list[Pick]
    done: DoneMessage
    root_positions: np.ndarray  # (T, 3) metres, the hip
    rotations: np.ndarray  # (T, J, 4) local quaternions
    positions: np.ndarray  # (T, J, 3) world joint positions, metres
    segment_ids: np.ndarray  # (T,) plan segment per frame
    pick_starts: np.ndarray  # (P,) output frame where each pick starts
    pick_ids: np.ndarray  # (T,) index into picks per frame

    @property
    def nframes(self) -> int:
        return int(self.root_positions.shape[0])


def render(
    stages: EvalStages,
    *,
    seed: int,
    method: str,
    story: str | None = None,
    scene: Scene | None = None,
    plan: Plan | None = None,
    start: StartPose | None = None,
) -> Rendered:
    """Generate `story` in `scene` (planned by the pipeline) or the given `plan`, at 30 fps.

    A plan is generated in `scene` too (None: the open floor, where the paper's paths lie); the
    result's content hash covers the plan handed in."""
    if (story is None) == (plan is None):
        raise ValueError("give either a story (with its scene) or a plan")
    if story is not None and scene is None:
        raise ValueError("a story needs its scene")
    request = GenerateRequest(
        story=story if story is not None else PLAN_STORY,
        scene=scene,
        seed=seed,
        fps=FPS,
        blend_method=method,
    )
    picks: list[Pick] = []
    chunks: list[FrameChunk] = []
    done: DoneMessage | None = None
    with stages.pipeline.start(request, plan, start=start) as generation:
        planned = generation.planned
        for kind, payload in generation.events():
            if kind == "pick":
                assert isinstance(payload, Pick)
                picks.append(payload)
            elif kind == "frames":
                assert isinstance(payload, FrameChunk)
                chunks.append(payload)
            elif kind == "done":
                assert isinstance(payload, DoneMessage)
                done = payload
    if done is None or not chunks:
        raise RuntimeError("the generation ended without its frames and done message")
    root = np.concatenate([c.root_positions for c in chunks]).astype(float)
    rotations = np.concatenate([c.rotations for c in chunks]).astype(float)
    segment_ids = np.concatenate([c.segment_ids for c in chunks])
    positions = joint_positions(stages.db.skeleton, rotations, root)
    starts = np.array([p.output_start_frame for p in picks], dtype=int)
    pick_ids = np.repeat(np.arange(len(picks)), [p.nframes for p in picks])[: root.shape[0]]
    generated = done.plan if done.plan is not None else planned  # no pick made: the plan as it was
    return Rendered(planned, generated, picks, done, root, rotations, positions, segment_ids, starts, pick_ids)
