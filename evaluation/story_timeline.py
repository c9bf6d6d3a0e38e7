"""The plan laid onto the motion as generated: segment frame spans of a result, the plan path
re-timed onto them, and the place-keeping measures (arrival, drift, trajectory error).

A result (proto.v1.gateway.GenerateResult as a dict) carries `timeline`, each segment's
frames as generated (plan times are estimates that generation revises). Results without one
(older code) are read with the plan's own times. Frames are native 30 fps frames of the
output (the benchmark generates at 30 fps). Ground points are (x, z) metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.story_metrics import ground_distances
from motioncore import CANONICAL_FPS


@dataclass(frozen=True)
class Span:
    index: int  # plan segment index
    start: int  # first output frame
    stop: int  # one past the last output frame


def segment_spans(result: dict) -> tuple[list[Span], str]:
    """Each plan segment's frames [start, stop) in the output, and where they came from:
    "timeline" (the result's generated times) or "plan" (its plan's times, when the result
    has no timeline)."""
    nframes = int(result["nframes"])
    timeline = result.get("timeline") or []
    if timeline:
        spans = [Span(int(t["index"]), int(t["start_frame"]), int(t["stop_frame"])) for t in timeline]
        source = "timeline"
    else:
        fps = float(result["plan"].get("fps", CANONICAL_FPS))
        spans = [
            Span(int(s["index"]), int(round(s["start_s"] * fps)), int(round(s["end_s"] * fps)))
            for s in result["plan"]["segments"]
        ]
        source = "plan"
    return [Span(s.index, min(s.start, nframes), min(max(s.stop, s.start), nframes)) for s in spans], source


def retimed_plan_path(segments: list[dict], spans: list[Span], nframes: int) -> np.ndarray:
    """(nframes, 2) plan position at every output frame, the plan re-timed onto the spans.

    Each locomotion segment's path (n samples, first at its start, last at its end) is
    stretched linearly onto its generated frames: frame start + k is at path parameter
    k / (stop - start) * (n - 1), so with the plan's own times this is the plan's S(t). An
    action stays at path[0]. Frames no span covers keep the previous segment's end point.
    """
    by_index = {int(s["index"]): s for s in segments}
    target = np.full((nframes, 2), np.nan)
    last = None
    for span in sorted(spans, key=lambda s: s.start):
        seg = by_index[span.index]
        path = np.asarray(seg["path"], dtype=np.float64).reshape(-1, 2)
        n = span.stop - span.start
        if n <= 0:
            continue
        if seg["kind"] == "locomotion" and len(path) > 1:
            u = np.arange(n) / n * (len(path) - 1)
            target[span.start : span.stop, 0] = np.interp(u, np.arange(len(path)), path[:, 0])
            target[span.start : span.stop, 1] = np.interp(u, np.arange(len(path)), path[:, 1])
        else:
            target[span.start : span.stop] = path[0]
        last = span.stop
        target[last:] = path[-1]  # overwritten by later spans
    if last is None:
        raise ValueError("no segment covers any frame")
    first = np.flatnonzero(~np.isnan(target[:, 0]))[0]
    target[:first] = target[first]
    return target


def arrival_errors(
    hip_xz: np.ndarray, segments: list[dict], spans: list[Span], places: dict[str, list[float]]
) -> list[dict]:
    """Ground distance hip -> named place at the end of each locomotion segment that has a
    location: [{"segment", "place", "frame", "error_m"}].

    The end is the segment's last path sample, at frame `stop` (the next segment's first;
    the last frame for the final segment). Idle time filled with walking ("sits for ten
    seconds": duration_source "fill") wanders around and is not an arrival.
    """
    by_index = {int(s["index"]): s for s in segments}
    out = []
    for span in spans:
        seg = by_index[span.index]
        if seg["kind"] != "locomotion" or not seg.get("location") or seg.get("duration_source") == "fill":
            continue
        frame = min(span.stop, len(hip_xz) - 1)
        place = np.asarray(places[seg["location"]], dtype=np.float64)
        out.append(
            {
                "segment": span.index,
                "place": seg["location"],
                "frame": int(frame),
                "error_m": float(ground_distances(hip_xz[frame], place)),
            }
        )
    return out


def action_drift(hip_xz: np.ndarray, segments: list[dict], spans: list[Span]) -> np.ndarray:
    """Ground distance hip -> the action's place (path[0]) over every frame of every action
    segment, concatenated (one value per action frame)."""
    by_index = {int(s["index"]): s for s in segments}
    parts = [np.zeros(0)]
    for span in spans:
        seg = by_index[span.index]
        if seg["kind"] != "action" or span.stop <= span.start:
            continue
        place = np.asarray(seg["path"][0], dtype=np.float64)
        parts.append(ground_distances(hip_xz[span.start : span.stop], place))
    return np.concatenate(parts)
