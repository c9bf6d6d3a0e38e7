"""A plan resampled per output frame (30 fps): target position and facing, and plan checks.

Reads any object shaped like proto.v1.plan.Plan (duck typing: fps, duration_s, segments with
text, kind, start_s, end_s, path, facing; optional start_position / start_facing). Segment
boundaries are rounded to output frames: segment s covers [round(start_s * 30), round(end_s
* 30)). A locomotion path sampled at plan.fps is interpolated linearly in time; an action
stands at path[0]. Facings are interpolated as unit vectors (motioncore.schedule, the one
sampler of S(t)); a missing facing list is taken from the path's tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motioncore import CANONICAL_FPS, budget
from motioncore.character import direction_to_angle_deg
from motioncore.schedule import schedule_path_directions, schedule_path_positions
from proto.v1.errors import StageError
from proto.v1.plan import Plan


class PlanError(StageError, ValueError):
    """Bad plan input: PlanError(message, field), `field` the path of the offending value (422)."""

    type = "validation_error"
    status = 422


@dataclass(frozen=True)
class SegmentFrames:
    index: int
    text: str
    kind: str
    first: int  # first output frame
    stop: int  # one past the last output frame
    layer_text: str | None = None  # a layered locomotion segment's upper-body action text (plan.SegmentLayer)
    action: str = ""  # the plan's canonical action ('stand', 'walk-turn-left', ...)
    fill: bool = False  # standing time the planner filled in (duration_source 'fill'), not a stated action


@dataclass(frozen=True)
class PlanTrack:
    nframes: int  # round(duration_s * 30)
    positions: np.ndarray  # (nframes + 1, 2) target ground position per output frame, metres
    facing: np.ndarray  # (nframes + 1,) target facing per output frame, degrees
    segments: list[SegmentFrames]

    def position(self, frame: int) -> np.ndarray:
        return self.positions[min(max(frame, 0), self.nframes)]

    def facing_at(self, frame: int) -> float:
        return float(self.facing[min(max(frame, 0), self.nframes)])


def _finite(values: object, field: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise PlanError(f"{field} must be numbers", field) from None
    if not np.all(np.isfinite(arr)):
        raise PlanError(f"{field} contains NaN or infinite values", field)
    return arr


def _tangent_facing(path: np.ndarray, default: float) -> np.ndarray:
    if len(path) < 2:
        return np.full(len(path), default)
    d = np.gradient(path, axis=0)
    moving = np.linalg.norm(d, axis=1) > 1e-9
    angles = np.where(moving, direction_to_angle_deg(d), np.nan)
    # hold the last known heading where the path stands still
    out = np.empty(len(path))
    last = default
    for i, a in enumerate(angles):
        last = a if not math.isnan(a) else last
        out[i] = last
    return out


def plan_track(plan: Plan, *, max_text_chars: int = 200, max_duration_s: float = 3600.0) -> PlanTrack:
    """Validate a plan and resample it per output frame (PlanError naming the field)."""
    fps = float(getattr(plan, "fps", CANONICAL_FPS) or CANONICAL_FPS)
    duration = _finite(plan.duration_s, "plan.duration_s")
    if not duration > 0:
        raise PlanError(f"plan.duration_s must be > 0, got {float(duration)}", "plan.duration_s")
    if duration > max_duration_s:
        raise PlanError(f"plan.duration_s {float(duration)} exceeds the limit of {max_duration_s} s", "plan.duration_s")
    nframes = int(round(float(duration) * CANONICAL_FPS))
    segments = list(plan.segments)
    if not segments:
        raise PlanError("plan.segments is empty", "plan.segments")
    positions = np.zeros((nframes + 1, 2))
    facing_vec = np.zeros((nframes + 1, 2))
    out: list[SegmentFrames] = []
    expected_first = 0
    for i, seg in enumerate(segments):
        budget.check("reading the plan")  # a plan may hold 10,000 segments
        field = f"plan.segments[{i}]"
        text = (seg.text or "").strip()
        if not text:
            raise PlanError(f"{field}.text is empty", f"{field}.text")
        if len(text) > max_text_chars:
            raise PlanError(f"{field}.text has {len(text)} characters; the limit is {max_text_chars}", f"{field}.text")
        if seg.kind not in ("locomotion", "action"):
            raise PlanError(f"{field}.kind must be 'locomotion' or 'action', got {seg.kind!r}", f"{field}.kind")
        start_s = float(_finite(seg.start_s, f"{field}.start_s"))
        end_s = float(_finite(seg.end_s, f"{field}.end_s"))
        if not end_s > start_s:
            raise PlanError(f"{field} has a zero or negative duration ({start_s} to {end_s} s)", f"{field}.end_s")
        first, stop = int(round(start_s * CANONICAL_FPS)), int(round(end_s * CANONICAL_FPS))
        if first != expected_first:
            raise PlanError(
                f"{field}.start_s is {start_s} s but the previous segment ends at {expected_first / CANONICAL_FPS} s",
                f"{field}.start_s",
            )
        if stop <= first:
            raise PlanError(f"{field} is shorter than one frame at 30 fps", f"{field}.end_s")
        path = _finite(seg.path, f"{field}.path")
        if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0:
            raise PlanError(f"{field}.path must be a non-empty list of [x, z] points", f"{field}.path")
        facing = getattr(seg, "facing", None)
        if facing is not None and len(facing) == len(path):
            facing = _finite(facing, f"{field}.facing")
        else:
            facing = _tangent_facing(path, float(getattr(plan, "start_facing", 0.0) or 0.0))
        frames = np.arange(first, min(stop, nframes) + 1)
        t = frames / CANONICAL_FPS
        stands = seg.kind != "locomotion"
        positions[frames] = schedule_path_positions(path, start_s, fps, t, stands=stands)
        facing_vec[frames] = schedule_path_directions(facing, start_s, fps, t, stands=stands)
        layer = getattr(seg, "layer", None)
        layer_text = None
        if layer is not None and seg.kind == "locomotion":
            layer_text = (layer.text or "").strip()
            if not layer_text or len(layer_text) > max_text_chars:
                raise PlanError(f"{field}.layer.text must hold 1 to {max_text_chars} characters", f"{field}.layer.text")
        out.append(SegmentFrames(i, text, seg.kind, first, stop, layer_text, str(getattr(seg, "action", "") or ""),
                                 getattr(seg, "duration_source", None) == "fill"))
        expected_first = stop
    if expected_first != nframes:
        raise PlanError(
            f"plan.duration_s is {float(duration)} s but the segments end at {expected_first / CANONICAL_FPS} s",
            "plan.duration_s",
        )
    return PlanTrack(nframes, positions, direction_to_angle_deg(facing_vec), out)
