"""Plan vs generated motion with the built-in gait speeds and with the database's measured ones.

    .venv/bin/python -m bench.bench_gait_speeds [STORY] [SCENE_NAME]   # prints one JSON object

For each mode the example story is planned and generated (embedded pipeline, seed 7, the
inertialization transition so that the blender's checkpoint does not move the numbers); for
every locomotion segment it reports the plan's duration and speed, the duration as generated
and the arrival error (from the `done` timeline, where the pipeline reports one), how far the
generated hip is from the segment's end point at the plan's end time, and when it first comes
within 0.3 m of it (seconds after the plan's end; negative = early, null = never).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from motioncore import CANONICAL_FPS

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline

ARRIVED_M = 0.3


def _run(pipeline: Pipeline, story: str, scene_name: str) -> dict:
    from proto.v1.frames import FrameChunk
    from proto.v1.gateway import DoneMessage, GenerateRequest, SegmentTiming

    request = GenerateRequest(story=story, scene_name=scene_name, seed=7, format="json",
                              blend_method="inertialization")
    roots: list[np.ndarray] = []
    metrics: dict[str, object] = {}
    timeline: dict[int, SegmentTiming] = {}
    with pipeline.start(request) as generation:
        plan = generation.plan
        for _, obj in generation.events():
            if isinstance(obj, FrameChunk):
                roots.append(np.asarray(obj.root_positions)[:, [0, 2]])
            elif isinstance(obj, DoneMessage):
                metrics = obj.metrics.model_dump()
                # segment times as generated (arrival-driven), where the pipeline reports them
                timeline = {t.index: t for t in obj.timeline}
    hip = np.concatenate(roots)  # (T, 2) at the native 30 fps
    fps = CANONICAL_FPS
    segments = []
    for s in plan.segments:
        if s.kind != "locomotion":
            continue
        d = np.linalg.norm(hip - np.asarray(s.path[-1]), axis=1)
        start, end = int(round(s.start_s * fps)), min(int(round(s.end_s * fps)), len(hip) - 1)
        near = np.flatnonzero(d[start:] < ARRIVED_M)
        t = timeline.get(s.index)
        segments.append({
            "index": s.index, "action": s.action, "to": s.location, "plan_s": round(s.end_s - s.start_s, 2),
            "speed_mps": s.speed_mps, "short_at_plan_end_m": round(float(d[end]), 2),
            "arrives_after_plan_end_s": round((start + near[0]) / fps - s.end_s, 2) if len(near) else None,
            "generated_s": None if t is None else round(t.end_s - t.start_s, 2),
            "arrival_error_m": None if t is None else t.arrival_error_m,
        })
    return {"plan_s": round(plan.duration_s, 2), "generated_s": round(len(hip) / fps, 2),
            "trajectory_error_m": metrics.get("trajectory_error_m"), "warnings": plan.warnings,
            "locomotion": segments}


def run(story_file: str = "examples/stories/park.txt", scene_name: str = "park") -> dict:
    from gateway.pipeline.factory import build_pipeline
    from gateway.pipeline.inprocess import InProcessScheduler
    from gateway.settings import GatewaySettings

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    story = Path(story_file).read_text(encoding="utf-8")
    scheduler = pipeline.stages.scheduler
    assert isinstance(scheduler, InProcessScheduler)  # embedded: the table is the in-process client's
    measured = scheduler.gait_speeds
    out: dict[str, object] = {"story": story_file, "scene": scene_name}
    try:
        scheduler.gait_speeds = None
        out["constants"] = _run(pipeline, story, scene_name)
    finally:
        scheduler.gait_speeds = measured
    out["measured"] = _run(pipeline, story, scene_name)
    return out


if __name__ == "__main__":
    print(json.dumps(run(*sys.argv[1:3])))
