"""Frame-level checks between the characters of one story, and the plan edit that resolves one.

Pure functions over numpy arrays and plans. Conventions: ground points (x, z) in metres;
frame k of every character is at t = k / fps on the one shared clock; a character whose motion
has ended stands at its last frame (that is where the player shows it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motioncore import CANONICAL_FPS
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import BusyClip, Pick


def padded(xz: np.ndarray, nframes: int) -> np.ndarray:
    """(nframes, 2): the ground track (T, 2), its last point held after its end."""
    xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
    if not len(xz):
        raise ValueError("a character without frames has no position")
    if len(xz) >= nframes:
        return xz[:nframes]
    return np.concatenate([xz, np.repeat(xz[-1:], nframes - len(xz), axis=0)])


def hip_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T,) ground distance between two characters' hips (T_a, 2) and (T_b, 2) at every frame
    of the longer one (T = max(T_a, T_b))."""
    n = max(len(a), len(b))
    return np.linalg.norm(padded(a, n) - padded(b, n), axis=1)


def close_runs(distances: np.ndarray, min_m: float) -> list[tuple[int, int]]:
    """Runs [first, last] (inclusive frame indices) where distances (T,) < min_m, in order."""
    below = np.asarray(distances) < min_m
    if not below.any():
        return []
    edges = np.diff(np.concatenate([[0], below.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(s), int(e) - 1) for s, e in zip(starts, stops, strict=True)]


@dataclass(frozen=True)
class ClipOverlap:
    """Two characters playing frames of the same database clip at the same output frames."""

    clip_id: int
    first: int  # first shared output frame (30 fps)
    stop: int  # one past the last
    segment_a: int
    segment_b: int


def clause_of(segment: Segment) -> tuple[str, tuple[int, ...]] | None:
    """The story clause a segment came from (text and span), or None when it says none."""
    if segment.source is None or segment.story_span is None:
        return None
    return segment.source, tuple(segment.story_span)


def same_clause(a: Segment, b: Segment) -> bool:
    """Both segments came from one clause ("Anna and Ben wave"): the story says they do the same thing."""
    ca = clause_of(a)
    return ca is not None and ca == clause_of(b)


def _matched(pick: Pick) -> bool:
    # a held standing pose (Pick.hold) is one still frame, not a captured take played back
    return pick.hold is None


def clip_overlaps(picks_a: Sequence[Pick], plan_a: Plan, picks_b: Sequence[Pick], plan_b: Plan) -> list[ClipOverlap]:
    """Where two characters play the same clip at the same output frames (30 fps), other than
    segments of one clause and held standing poses."""
    out = []
    by_clip: dict[int, list[Pick]] = {}
    for p in picks_b:
        if _matched(p):
            by_clip.setdefault(p.clip.clip_id, []).append(p)
    for p in picks_a:
        if not _matched(p):
            continue
        a0, a1 = p.output_start_frame, p.output_start_frame + p.nframes
        for q in by_clip.get(p.clip.clip_id, []):
            b0, b1 = q.output_start_frame, q.output_start_frame + q.nframes
            lo, hi = max(a0, b0), min(a1, b1)
            if lo >= hi:
                continue
            if same_clause(plan_a.segments[p.segment_index], plan_b.segments[q.segment_index]):
                continue
            out.append(ClipOverlap(p.clip.clip_id, lo, hi, p.segment_index, q.segment_index))
    return out


def _other_segments(shared: Sequence[int], nsegments: int) -> list[tuple[int, int | None]]:
    """The runs [first, stop) of segment indices 0..nsegments-1 outside `shared` (sorted); stop
    None: the plan's end."""
    out, first = [], 0
    for k in [*shared, nsegments]:
        if k > first:
            out.append((first, None if k >= nsegments else k))
        first = k + 1
    return out


def busy_clips(others: Sequence[tuple[Sequence[Pick], Plan]], plan: Plan) -> list[BusyClip]:
    """What retrieval must not pick for `plan`'s character: every other character's matched
    clips over the frames it plays them; a pick of a clause `plan` shares ("they meet at the
    gate") is busy for `plan`'s other segments only, so doing the same thing is allowed only
    while both do it."""
    by_clause: dict[tuple[str, tuple[int, ...]], list[int]] = {}
    for k, segment in enumerate(plan.segments):
        clause = clause_of(segment)
        if clause is not None:
            by_clause.setdefault(clause, []).append(k)
    out = []
    for picks, other_plan in others:
        for p in picks:
            if not _matched(p):
                continue
            frames = {"clip_id": p.clip.clip_id, "start_frame": p.output_start_frame,
                      "stop_frame": p.output_start_frame + p.nframes}
            shared = by_clause.get(clause_of(other_plan.segments[p.segment_index]))  # type: ignore[arg-type]
            if shared is None:
                out.append(BusyClip(**frames))
                continue
            out.extend(BusyClip(**frames, start_segment=first, stop_segment=stop)
                       for first, stop in _other_segments(shared, len(plan.segments)))
    return out


# a fill that takes a wait's time keeps at least this long, seconds (the walker's FILL_MIN_FRAMES)
FILL_KEPT_S = 6 / CANONICAL_FPS


def is_fill(segment: Segment) -> bool:
    """A standing fill the planner made (its length is free)."""
    return segment.kind == "action" and segment.duration_source == "fill"


def _absorbing_fill(plan: Plan, before: int, wait_s: float) -> int | None:
    """The first standing fill from segment `before` on that can give `wait_s` of its time and
    keep FILL_KEPT_S, in a plan whose fills end on the clock (Plan.fills_on_clock); None: none."""
    if not plan.fills_on_clock:
        return None
    for k in range(before, len(plan.segments)):
        s = plan.segments[k]
        if is_fill(s) and s.end_s - s.start_s - wait_s >= FILL_KEPT_S - 1e-9:
            return k
    return None


def with_wait(plan: Plan, before: int, nframes: int, why: str, *, absorbed: bool = True) -> Plan:
    """The plan with the character standing for `nframes` (30 fps) where segment `before`
    begins, facing the way that segment starts, and every later segment that much later; in a
    plan whose fills end on the clock and with `absorbed`, only up to the first fill that can
    take the wait's time (it starts later and ends when it did), so the ties after it keep
    their times. Not `absorbed`: a wait for someone running late, who stays that late."""
    if not 0 <= before < len(plan.segments):
        raise ValueError(f"no segment {before} in a plan of {len(plan.segments)}")
    if nframes <= 0:
        raise ValueError("a wait lasts at least one frame")
    wait_s = nframes / CANONICAL_FPS
    fill = _absorbing_fill(plan, before, wait_s) if absorbed else None
    seg = plan.segments[before]
    segments = [s.model_copy() for s in plan.segments[:before]]
    start = seg.start_s
    segments.append(Segment(
        index=before, text="stand", kind="action", action="stand", style=seg.style,
        start_s=start, end_s=round(start + wait_s, 9), location=None,
        path=[list(seg.path[0])], facing=[float(seg.facing[0])], duration_source="story",
        source=why,
    ))
    for k, s in enumerate(plan.segments[before:], start=before):
        shift = wait_s if fill is None or k <= fill else 0.0
        end_shift = wait_s if fill is None or k < fill else 0.0
        segments.append(s.model_copy(update={
            "index": s.index + 1, "start_s": round(s.start_s + shift, 9), "end_s": round(s.end_s + end_shift, 9),
        }))
    return plan.model_copy(update={
        "segments": segments, "duration_s": round(plan.duration_s + (wait_s if fill is None else 0.0), 9),
        "warnings": [*plan.warnings, why],
    })


__all__ = ["ClipOverlap", "busy_clips", "clause_of", "clip_overlaps", "close_runs", "hip_distances", "is_fill",
           "padded", "same_clause", "with_wait"]
