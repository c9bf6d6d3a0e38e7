"""Ground speed of the hip per locomotion content and style, measured from the clips.

The scheduler estimates how long a walk, run or dash takes from these numbers, so they must be
what the clips achieve, not what a gait "should" do (the Bandai runs move at about 2.7 m/s,
dashes at 3.6 m/s; the old constants said 3 and 5). Per clip:

    speed(t)   chord speed of the hip's ground point (x, z) over a 0.5 s window centred on t
               (one step: the lateral sway of the hip cancels, a curved walk loses < 1 %);
               near the ends the window slides inwards rather than shrinking
    steady     median of speed(t) over the frames after the first second
    accel_s    first time speed(t) reaches 90 % of steady, seconds from the start of the take
               (a run-up much shorter than the window reads up to ~0.1 s long)
    accel_m    ground distance from the start to there, metres
    step_m     median hip ground distance between successive foot strikes after the first
               second: a strike is a foot's contact starting (ankle or toe, the database's
               contacts), successive ones by alternate feet; None without contacts or strikes

A (content, style) row, and a content row over all its styles, take the median of each over
their clips, plus the slowest and fastest clip's steady speed. Clips shorter than the first
second plus one window say nothing steady and are left out.

The table is stored in the database's meta.json at build time and recomputed on open when it
is missing or was made by another `METHOD` (a few milliseconds over the memory-mapped roots).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

# Measurement recipe; a database whose stored table has another one is re-measured on open.
METHOD = "hip-chord-0.5s-median-after-1s/v2-steps"
SPEEDS_V1 = "hip-chord-0.5s-median-after-1s/v1"  # the same speeds, no step lengths: these are added on open
WINDOW_S = 0.5  # chord window, seconds (about one step)
SETTLE_S = 1.0  # frames before this are the take's start, not its steady gait
REACHED = 0.9  # fraction of steady speed that counts as "up to speed"

# The contents whose clips travel (the scheduler's LOCOMOTION_ACTIONS; a test keeps them equal).
LOCOMOTION_CONTENTS: tuple[str, ...] = (
    "walk", "run", "dash", "walk-back", "walk-left", "walk-right", "walk-turn-left", "walk-turn-right",
)


@dataclass(frozen=True)
class ClipGait:
    """One clip's measured gait."""

    steady_mps: float  # median hip ground speed after the first second, m/s
    accel_s: float  # time from the take's start to 90 % of steady, seconds
    accel_m: float  # ground distance covered meanwhile, metres
    step_m: float | None = None  # median hip ground distance between alternate foot strikes, metres


def foot_strikes(contacts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(frames (S,), feet (S,)) of every foot strike in (T, 4) contacts (left ankle, left toe,
    right ankle, right toe; 0/1), in time order: a strike is the first frame of a foot's
    contact (ankle or toe); foot 0 = left, 1 = right."""
    contacts = np.asarray(contacts)
    if contacts.ndim != 2 or contacts.shape[1] != 4:
        raise ValueError(f"contacts must have shape (T, 4), got {contacts.shape}")
    frames, feet = [], []
    for foot, cols in enumerate(((0, 1), (2, 3))):
        down = contacts[:, cols].max(axis=1) > 0.5
        onset = np.flatnonzero(down[1:] & ~down[:-1]) + 1
        frames.append(onset)
        feet.append(np.full(len(onset), foot))
    f, foot_of = np.concatenate(frames), np.concatenate(feet)
    order = np.argsort(f, kind="stable")
    return f[order], foot_of[order]


def step_lengths(ground: np.ndarray, frames: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """(S-1 or fewer,) hip ground distance, metres, between successive strikes of alternate
    feet: `frames` (S,) index the (T, 2) ground trajectory, `feet` (S,) say which foot."""
    ground = np.asarray(ground, dtype=np.float64)
    if ground.ndim != 2 or ground.shape[1] != 2:
        raise ValueError(f"ground trajectory must have shape (T, 2), got {ground.shape}")
    alternate = feet[1:] != feet[:-1]
    return np.linalg.norm(ground[frames[1:]] - ground[frames[:-1]], axis=1)[alternate]


def window_speeds(ground: np.ndarray, fps: float, window_s: float = WINDOW_S) -> np.ndarray:
    """(T,) chord speed, m/s, of a (T, 2) ground trajectory over a window centred on each frame.

    The window is `round(window_s * fps)` frames (at least 1); near the ends it slides inwards
    so that every value spans the full window (a take that starts moving is not read as
    starting from rest). Raises ValueError on a bad shape or fewer than 2 frames.
    """
    ground = np.asarray(ground, dtype=np.float64)
    if ground.ndim != 2 or ground.shape[1] != 2:
        raise ValueError(f"ground trajectory must have shape (T, 2), got {ground.shape}")
    nframes = len(ground)
    if nframes < 2:
        raise ValueError("a speed needs at least 2 frames")
    w = int(np.clip(round(window_s * fps), 1, nframes - 1))
    start = np.clip(np.arange(nframes) - w // 2, 0, nframes - 1 - w)
    chord = np.linalg.norm(ground[start + w] - ground[start], axis=1)
    return chord * (fps / w)


def measure_clip(ground: np.ndarray, fps: float,
                 strikes: tuple[np.ndarray, np.ndarray] | None = None) -> ClipGait | None:
    """The gait of one (T, 2) hip ground trajectory (and its foot strikes, `foot_strikes`, in
    the clip's frames, for the step length); None when it is too short to settle."""
    settle = int(round(SETTLE_S * fps))
    if len(ground) < settle + int(round(WINDOW_S * fps)) + 1:
        return None
    speed = window_speeds(ground, fps)
    steady = float(np.median(speed[settle:]))
    if steady <= 1e-3:
        return None  # a take that never leaves its spot has no gait to measure
    reached = np.flatnonzero(speed >= REACHED * steady)
    k = int(reached[0])  # exists: the median of speed[settle:] is >= 0.9 of itself
    # straight-line distance: a run-up is short and straight, and the hip's sway would
    # lengthen a frame-by-frame arc most where the take is slowest
    steps = None
    if strikes is not None:
        later = strikes[0] >= settle
        steps = step_lengths(ground, strikes[0][later], strikes[1][later])
    step = float(np.median(steps)) if steps is not None and len(steps) else None
    return ClipGait(steady, k / fps, float(np.linalg.norm(ground[k] - ground[0])), step)


def _row(content: str, style: str | None, gaits: list[ClipGait]) -> dict:
    steady = np.array([g.steady_mps for g in gaits])
    return {
        "content": content,
        "style": style,
        "steady_mps": round(float(np.median(steady)), 4),
        "min_mps": round(float(steady.min()), 4),
        "max_mps": round(float(steady.max()), 4),
        "accel_s": round(float(np.median([g.accel_s for g in gaits])), 4),
        "accel_m": round(float(np.median([g.accel_m for g in gaits])), 4),
        "clips": len(gaits),
        "step_m": round(float(np.median(steps)), 4) if (steps := [g.step_m for g in gaits if g.step_m]) else None,
    }


def _clip_fields(clip: object) -> tuple[str, str | None, int, int]:
    """(content, style, start, nframes) of a ClipInfo or its dict."""
    if isinstance(clip, dict):
        return clip["content"], clip["style"], clip["start"], clip["nframes"]
    return clip.content, clip.style, clip.start, clip.nframes  # type: ignore[attr-defined]


def gait_speed_table(clips: list, root_positions: np.ndarray, fps: float,
                     contacts: np.ndarray | None = None) -> dict:
    """The table for a database's clips (ClipInfo or their dicts), (N, 3) root positions and
    (N, 4) foot contacts (None: no step lengths).

    Returns {"method", "window_s", "rows": [...]}, rows sorted by content then style, content
    rows (style None, all styles together) first; each row has the keys of `_row` (speeds in
    m/s, accel_s in seconds, accel_m and step_m in metres, clips a count).
    """
    by_style: dict[tuple[str, str | None], list[ClipGait]] = defaultdict(list)
    all_strikes = None if contacts is None else foot_strikes(contacts)  # once, over every clip
    for clip in clips:
        content, style, start, nframes = _clip_fields(clip)
        if content not in LOCOMOTION_CONTENTS:
            continue
        ground = np.asarray(root_positions[start : start + nframes, [0, 2]], dtype=np.float64)
        strikes = None
        if all_strikes is not None:
            lo, hi = np.searchsorted(all_strikes[0], [start, start + nframes])
            strikes = (all_strikes[0][lo:hi] - start, all_strikes[1][lo:hi])
        gait = measure_clip(ground, fps, strikes)
        if gait is not None:
            by_style[(content, style)].append(gait)
    rows = []
    for content in sorted({c for c, _ in by_style}):
        styles = sorted((s for c, s in by_style if c == content), key=lambda s: s or "")
        rows.append(_row(content, None, [g for s in styles for g in by_style[(content, s)]]))
        rows += [_row(content, s, by_style[(content, s)]) for s in styles if s is not None]
    return {"method": METHOD, "window_s": WINDOW_S, "rows": rows}


def with_step_lengths(table: dict, clips: list, root_positions: np.ndarray, fps: float,
                      contacts: np.ndarray) -> dict:
    """A `SPEEDS_V1` table (same speeds, made before step lengths were measured) with each
    row's step_m added: only the foot strikes are read (tens of milliseconds, not the speeds'
    window over every frame)."""
    frames, feet = foot_strikes(contacts)
    settle = int(round(SETTLE_S * fps))
    per: dict[tuple[str, str | None], list[float]] = defaultdict(list)
    for clip in clips:
        content, style, start, nframes = _clip_fields(clip)
        if content not in LOCOMOTION_CONTENTS:
            continue
        lo, hi = np.searchsorted(frames, [start + settle, start + nframes])
        if hi - lo < 2:
            continue
        f = frames[lo:hi]
        ground = np.asarray(root_positions[f][:, [0, 2]], dtype=np.float64)
        steps = step_lengths(ground, np.arange(len(f)), feet[lo:hi])
        if len(steps):
            per[(content, style)].append(float(np.median(steps)))
    rows = []
    for row in table["rows"]:
        got = ([m for (c, _), ms in per.items() if c == row["content"] for m in ms] if row["style"] is None
               else per.get((row["content"], row["style"]), []))
        rows.append({**row, "step_m": round(float(np.median(got)), 4) if got else None})
    return {**table, "method": METHOD, "rows": rows}
