"""The plan on the generated clock.

A plan's times are estimates: retrieval ends a locomotion segment when the character has
arrived, so its picks may take more or fewer frames than planned (actions keep their stated
frames). The gateway matches every pick before the first frame (matching 60 s of motion
costs about a tenth of a second), so every result — the plan message the player draws, the
BVH header's frame count, the metrics, the done message — describes the motion as generated.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.character import angle_to_direction, direction_to_angle_deg
from motioncore.retiming import segment_bounds, stretch
from proto.v1.gateway import SegmentTiming
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick


def segment_frames(picks: Sequence[Pick], nsegments: int) -> list[tuple[int, int]]:
    """Per plan segment, the [first, stop) native frames its picks played."""
    return segment_bounds(
        [p.segment_index for p in picks], [p.output_start_frame for p in picks], [p.nframes for p in picks], nsegments
    )


def revised_plan(plan: Plan, bounds: Sequence[tuple[int, int]]) -> Plan:
    """The plan with each segment's times as generated; a locomotion path (sampled at plan.fps)
    is resampled onto its new duration, so S(t) of the revised plan follows the same route."""
    segments = []
    for seg, (first, stop) in zip(plan.segments, bounds, strict=True):
        start_s, end_s = first / CANONICAL_FPS, max(stop, first + 1) / CANONICAL_FPS
        update: dict = {"start_s": start_s, "end_s": end_s}
        if seg.kind == "locomotion" and len(seg.path) > 1:
            samples = int(round((end_s - start_s) * plan.fps)) + 1
            # tolist: the same Python floats as float() of each value, without a loop per point
            update["path"] = np.asarray(stretch(np.asarray(seg.path, dtype=float), samples), dtype=float).tolist()
            dirs = stretch(angle_to_direction(np.asarray(seg.facing, dtype=float)), samples)
            update["facing"] = np.asarray(direction_to_angle_deg(dirs), dtype=float).tolist()
        segments.append(seg.model_copy(update=update))
    duration = max(bounds[-1][1], 1) / CANONICAL_FPS if bounds else plan.duration_s
    return plan.model_copy(update={"segments": segments, "duration_s": duration})


def segment_timings(
    planned: Plan, revised: Plan, bounds: Sequence[tuple[int, int]], hip_xz: np.ndarray, arrival_radius_m: float
) -> list[SegmentTiming]:
    """SegmentTiming per segment; a locomotion segment's arrival is judged on the hip (T, 2)
    ground positions of the native frames at its last frame."""
    out = []
    for seg, new, (first, stop) in zip(planned.segments, revised.segments, bounds, strict=True):
        arrived = error = None
        if seg.kind == "locomotion" and stop > first and stop - 1 < len(hip_xz):
            error = float(np.linalg.norm(hip_xz[stop - 1] - np.asarray(seg.path[-1], dtype=float)))
            arrived = error <= arrival_radius_m + 1e-6
        out.append(
            SegmentTiming(
                index=seg.index,
                start_frame=first,
                stop_frame=stop,
                start_s=round(new.start_s, 6),
                end_s=round(new.end_s, 6),
                planned_start_s=seg.start_s,
                planned_end_s=seg.end_s,
                arrived=arrived,
                arrival_error_m=None if error is None else round(error, 4),
            )
        )
    return out


__all__ = ["revised_plan", "segment_frames", "segment_timings"]
