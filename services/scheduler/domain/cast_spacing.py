"""Hips apart at every plan frame: every character's S(t) sampled (the one plan sampler,
sampling.plan_positions_at) at every frame; where two come closer than SPACING_MARGIN_M (a
margin over proto.v1.cast.MIN_HIP_SEPARATION_M for the generated motion's drift), one of them
gives way: the one walking (the later to set off, when both are) waits before its walk, or,
when the other stands still all along the walk, routes around them (a round obstacle where
they stand, the same path planner). A wait is taken back out of a later standing 'fill' of the
same character where there is one, so later meetings keep their times. Every track then ends
with the last one.

Segments are changed in place (and new ones inserted): the interactions hold them by identity.
"""

from __future__ import annotations

import math

import numpy as np

from proto.v1.cast import MIN_HIP_SEPARATION_M
from proto.v1.plan import CircleObstacle, Plan, Scene, SceneLocation, SceneStart, Segment
from services.scheduler.domain.cast_interactions import Tie
from services.scheduler.domain.obstacles import obstacle_set
from services.scheduler.domain.paths import SceneGraph, resample
from services.scheduler.domain.reachability import position_problems
from services.scheduler.domain.sampling import plan_positions_at
from services.scheduler.domain.timeline import _facings

SPACING_MARGIN_M = 0.8  # plan-level hip separation kept, metres (> MIN_HIP_SEPARATION_M)
MAX_FIXES = 60  # waits and detours tried before the rest is reported
WAIT_STEP_S = 0.5  # the shortest wait a character is given to let another pass, seconds
MAX_WAIT_S = 20.0  # longest total wait before one segment; beyond it, route around or report
MOVE_ON_S = 3.0  # a standing character who moves on within this is waited for, not walked around
assert SPACING_MARGIN_M > MIN_HIP_SEPARATION_M


def positions(plans: dict[str, Plan]) -> tuple[list[str], np.ndarray]:
    """(names, (C, F + 1, 2)): every character's planned ground position at every frame of
    the longest plan (the plan sampler, sampling.plan_positions_at)."""
    names = list(plans)
    fps = next(iter(plans.values())).fps
    nframes = max(int(round(p.duration_s * fps)) for p in plans.values())
    times = np.arange(nframes + 1) / fps
    return names, np.stack([plan_positions_at(plans[n], times) for n in names])


def _row(plan: Plan) -> np.ndarray:
    """(F + 1, 2): the plan's ground position at each of its frames (beyond them it stands)."""
    n = int(round(plan.duration_s * plan.fps))
    return plan_positions_at(plan, np.arange(n + 1) / plan.fps)


def min_separation(plans: dict[str, Plan]) -> tuple[float, int, int, int]:
    """(closest hip distance over every pair and frame, metres; frame; character a; b)."""
    _, pos = positions(plans)
    best = (float("inf"), -1, -1, -1)
    for a in range(len(pos)):
        for b in range(a + 1, len(pos)):
            d = np.hypot(*(pos[a] - pos[b]).T)
            f = int(np.argmin(d))
            if d[f] < best[0]:
                best = (float(d[f]), f, a, b)
    return best


def keep_apart(plans: dict[str, Plan], ties: list[Tie], clearance_m: float, scene: Scene
               ) -> tuple[dict[str, Plan], list[str]]:
    """The plans with hips >= SPACING_MARGIN_M apart at every frame where a wait or a detour
    can do it; warnings name what is left."""
    notes: list[str] = []
    fps = next(iter(plans.values())).fps
    waited: dict[int, int] = {}  # id(segment) -> frames of waiting inserted before it
    hopeless: set[tuple[int, int]] = set()  # (id, id) of segment pairs no wait or detour separates
    names = list(plans)
    tied = frozenset(id(x) for t in ties for x in (t.segment, t.other_segment) if x is not None)
    rows = {n: _row(plans[n]) for n in names}  # each character's positions; only a changed one is sampled again
    for _ in range(MAX_FIXES):
        width = max(len(r) for r in rows.values())
        pos = np.stack([np.concatenate([r, np.repeat(r[-1:], width - len(r), axis=0)]) for r in rows.values()])
        hit = _first_conflict(plans, names, pos, hopeless)
        if hit is None:
            break
        f, a, b = hit
        changed = _give_way(plans, names, pos, f, a, b, waited, clearance_m, scene, fps, tied)
        if changed is None:
            sa, sb = (plans[names[c]].segments[_active(plans[names[c]], f)] for c in (a, b))
            hopeless.add((id(sa), id(sb)))
        else:
            rows[names[changed]] = _row(plans[names[changed]])
    _repad(plans)
    sep, f, a, b = min_separation(plans)
    if sep < SPACING_MARGIN_M:
        names = list(plans)
        notes.append(f"{names[a]} and {names[b]} come {sep:.2f} m close at {f / fps:.2f} s (the plan keeps "
                     f"{SPACING_MARGIN_M} m where a wait or a detour can).")
    return plans, notes


def _first_conflict(plans: dict[str, Plan], names: list[str], pos: np.ndarray,
                    hopeless: set[tuple[int, int]]) -> tuple[int, int, int] | None:
    """(frame, a, b) of the earliest pair closer than the margin, leaving out hopeless ones."""
    best: tuple[int, int, int] | None = None
    for a in range(len(pos)):
        for b in range(a + 1, len(pos)):
            for f in np.flatnonzero(np.hypot(*(pos[a] - pos[b]).T) < SPACING_MARGIN_M):
                if best is not None and f >= best[0]:
                    break
                sa = plans[names[a]].segments[_active(plans[names[a]], int(f))]
                sb = plans[names[b]].segments[_active(plans[names[b]], int(f))]
                if (id(sa), id(sb)) not in hopeless:
                    best = (int(f), a, b)
                    break
    return best


def _active(plan: Plan, f: int) -> int:
    fps = plan.fps
    for i, s in enumerate(plan.segments):
        if int(round(s.start_s * fps)) <= f < int(round(s.end_s * fps)):
            return i
    return len(plan.segments) - 1


def _arrived(plan: Plan, f: int) -> float:
    """When the character last stopped walking before frame f, seconds (-1: never walked)."""
    k = _active(plan, f)
    return next((plan.segments[j].end_s for j in range(k, -1, -1) if plan.segments[j].kind == "locomotion"), -1.0)


def _moving(seg: Segment) -> bool:
    return seg.kind == "locomotion" and len(seg.path) > 1 and np.hypot(
        *(np.asarray(seg.path[-1]) - np.asarray(seg.path[0]))) + np.ptp(np.asarray(seg.path), axis=0).sum() > 1e-3


def _give_way(plans: dict[str, Plan], names: list[str], pos: np.ndarray, f: int, a: int, b: int,
              waited: dict[int, int], clearance_m: float, scene: Scene, fps: float,
              tied: frozenset[int]) -> int | None:
    """One fix for the conflict at frame f between characters a and b: the one it changed, or
    None when nothing helps."""
    segs = {c: _active(plans[names[c]], f) for c in (a, b)}
    movers = [c for c in (a, b) if _moving(plans[names[c]].segments[segs[c]])]
    if not movers:  # both standing: the one who came later steps aside
        later = sorted((a, b), key=lambda c: -_arrived(plans[names[c]], f))
        return next((c for c in later if _step_aside(plans[names[c]], f, pos[b if c == a else a, f], clearance_m,
                                                    scene, tied)), None)
    # who has begun to give way goes on doing so (no turns at waiting); else the later to set off
    movers.sort(key=lambda c: (-waited.get(id(plans[names[c]].segments[segs[c]]), 0),
                               -plans[names[c]].segments[segs[c]].start_s))
    for c in movers:
        other = b if c == a else a
        plan = plans[names[c]]
        k = segs[c]
        seg = plan.segments[k]
        close = np.hypot(*(pos[c, f:] - pos[other, f:]).T) < SPACING_MARGIN_M
        run = int(np.argmin(close)) if not close.all() else len(close)
        # the other stays where they are through the close passage and a while after: waiting
        # for them to go cannot help, a detour can
        still = np.ptp(pos[other, f:f + run + int(MOVE_ON_S * fps) + 1], axis=0).max() < 0.05
        lo, hi = int(round(seg.start_s * fps)), int(round(seg.end_s * fps))
        standing = [pos[o, lo] for o in range(len(pos)) if o != c and o != other
                    and np.ptp(pos[o, lo:hi + 1], axis=0).max() < 0.05]
        if still and _detour(plan, k, [pos[other, f], *standing], clearance_m, scene, tied):
            return c
        if waited.get(id(seg), 0) < MAX_WAIT_S * fps:
            # wait for them to pass: at most until their walk ends (then a detour, if needed)
            theirs = plans[names[other]].segments[_active(plans[names[other]], f)]
            left = int(round(theirs.end_s * fps)) - f if _moving(theirs) else run
            n = max(int(round(WAIT_STEP_S * fps)), min(run, left + int(round(WAIT_STEP_S * fps))))
            if _insert_idle(plan, k, n, tied):
                waited[id(seg)] = waited.get(id(seg), 0) + n
                return c
    return None


def _detour(plan: Plan, k: int, people: list[np.ndarray], clearance_m: float, scene: Scene,
            tied: frozenset[int]) -> bool:
    """Route segment k around the people standing at `people` (the first is the one in the way;
    same end points); later segments move by the change in its length."""
    path = np.asarray(plan.segments[k].path, dtype=np.float64)
    reach = SPACING_MARGIN_M + 0.05 + 1e-6
    at = people[0]
    if min(np.hypot(*(path[0] - at)), np.hypot(*(path[-1] - at))) < reach:
        return False  # they stand where the walk starts or ends: a wait, or another end (_step_aside)
    people = [p for p in people if min(np.hypot(*(path[0] - p)), np.hypot(*(path[-1] - p))) >= reach]
    return _reroute(plan, k, path[0], path[-1], people, clearance_m, scene, tied)


Route = tuple[np.ndarray, np.ndarray, float]  # dense points, their arc lengths, length


def _route(start: np.ndarray, end: np.ndarray, people: list[np.ndarray], facing: float, clearance_m: float,
           scene: Scene) -> Route | None:
    """The planner's path from `start` to `end` around round obstacles where `people` stand."""
    if np.hypot(*(end - start)) <= 1e-6:
        return None
    radius = SPACING_MARGIN_M + 0.05 - clearance_m
    detour = scene.model_copy(update={
        "start": SceneStart(position=[float(start[0]), float(start[1])], facing=facing),
        "locations": [SceneLocation.model_construct(name="@end", aliases=[], position=[float(end[0]), float(end[1])],
                                                    facing=None)],
        "obstacles": [*scene.obstacles, *(CircleObstacle(kind="circle", center=[float(p[0]), float(p[1])],
                                                         radius=max(radius, 0.05)) for p in people)]})
    return SceneGraph.build(detour, clearance_m).smoothed_arc(0, 1)


def _reroute(plan: Plan, k: int, start: np.ndarray, end: np.ndarray, people: list[np.ndarray],
             clearance_m: float, scene: Scene, tied: frozenset[int]) -> bool:
    """Segment k (locomotion) planned again from `start` to `end` around round obstacles where
    `people` stand, at its speed; later segments move by the change in its length."""
    seg = plan.segments[k]
    route = _route(start, end, people, seg.facing[0], clearance_m, scene)
    if route is None:
        return False
    snap = _snapshot(plan)
    if not _apply(plan, k, route, tied):
        _restore(plan, snap)
        return False
    return True


def _apply(plan: Plan, k: int, route: Route, tied: frozenset[int]) -> bool:
    """Segment k follows `route` (its frames in proportion to the length); whether the extra
    time was taken back out of a later fill (see _absorb)."""
    seg = plan.segments[k]
    path = np.asarray(seg.path, dtype=np.float64)
    dense, cum, length = route
    old = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    n_old = len(path) - 1
    n_new = max(1, int(round(n_old * length / old))) if old > 1e-6 else max(1, n_old)
    samples = resample(dense, n_new, cum)
    facing = _facings(samples, seg.facing[0], 0.0)
    seg.path = np.round(samples, 4).tolist()
    seg.facing = np.round(facing, 2).tolist()
    fps = plan.fps
    seg.end_s = (int(round(seg.start_s * fps)) + n_new) / fps
    if seg.speed_mps is not None:
        seg.speed_mps = round(length * fps / n_new, 4)
    _shift(plan, k + 1, n_new - n_old)
    return _absorb(plan, k + 1, n_new - n_old, tied) if n_new >= n_old else True


def _step_aside(plan: Plan, f: int, other: np.ndarray, clearance_m: float, scene: Scene,
                tied: frozenset[int]) -> bool:
    """Two standing too close: the walk that brought this character here ends elsewhere (a spot
    SPACING_MARGIN_M + 0.1 m from the other, the nearest free one around where it stood), it
    stands there until it walks on, and its next walk sets off from there."""
    k = _active(plan, f)
    walk = next((j for j in range(k, -1, -1) if plan.segments[j].kind == "locomotion"
                 and len(plan.segments[j].path) > 1), None)
    if walk is None:
        return False
    here = np.asarray(plan.segments[walk].path[-1], dtype=np.float64)
    obs = obstacle_set(scene)
    away = here - other
    first = math.degrees(math.atan2(away[0], away[1])) if np.hypot(*away) > 1e-6 else 0.0
    r = SPACING_MARGIN_M + 0.1
    cand = [other + r * np.array([math.sin(math.radians(first + d)), math.cos(math.radians(first + d))])
            for d in (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)]
    cand.sort(key=lambda p: float(np.hypot(*(p - here))))
    problems = position_problems(np.asarray(cand), obs, clearance_m)
    spot = next((p for p, why in zip(cand, problems, strict=True) if why is None), None)
    if spot is None:
        return False
    start = np.asarray(plan.segments[walk].path[0], dtype=np.float64)
    there = _route(start, spot, [], plan.segments[walk].facing[0], clearance_m, scene)
    j = walk + 1
    while j < len(plan.segments) and plan.segments[j].kind == "action":
        j += 1
    on = None
    if j < len(plan.segments):  # the next walk sets off from the new spot
        nxt = plan.segments[j]
        on = _route(spot, np.asarray(nxt.path[-1], dtype=np.float64), [], nxt.facing[0], clearance_m, scene)
        if on is None:
            return False
    if there is None:
        return False
    snap = _snapshot(plan)
    ok = _apply(plan, walk, there, tied)
    for i in range(walk + 1, j):
        plan.segments[i].path = [[round(float(spot[0]), 4), round(float(spot[1]), 4)]]
    if on is not None:
        ok = _apply(plan, j + (len(plan.segments) - len(snap[0])), on, tied) and ok
    if not ok:
        _restore(plan, snap)
    return ok


def _shift(plan: Plan, k: int, n: int) -> None:
    fps = plan.fps
    for i in range(k, len(plan.segments)):
        s = plan.segments[i]
        s.index = i
        s.start_s = (int(round(s.start_s * fps)) + n) / fps
        s.end_s = (int(round(s.end_s * fps)) + n) / fps
    plan.duration_s = plan.segments[-1].end_s


def _insert_idle(plan: Plan, k: int, n: int, tied: frozenset[int]) -> bool:
    """A standing wait of n frames before segment k, where that segment starts, taken back out
    of a later fill; False (and nothing changed) when there is none to take it from: the
    character's later part would run late against the others' (whom it meets, who waits for
    it, what follows it in the story)."""
    snap = _snapshot(plan)
    seg = plan.segments[k]
    fps = plan.fps
    prev = plan.segments[k - 1] if k > 0 else None
    if prev is not None and prev.action == "stand" and prev.duration_source == "fill":
        prev.end_s = (int(round(prev.end_s * fps)) + n) / fps  # a wait already there: longer
        _shift(plan, k, n)
        if not _absorb(plan, k + 1, n, tied):
            _restore(plan, snap)
            return False
        return True
    start = int(round(seg.start_s * fps))
    idle = Segment.model_construct(
        index=k, text="stand", kind="action", action="stand", gait=None, style=None, start_s=start / fps,
        end_s=(start + n) / fps, location=prev.location if prev is not None and prev.kind == "action" else None,
        path=[list(seg.path[0])], facing=[prev.facing[-1] if prev is not None else seg.facing[0]], speed_mps=None,
        duration_source="fill", source=None, story_span=None, layer=None)
    plan.segments.insert(k, idle)
    _shift(plan, k + 1, n)
    if not _absorb(plan, k + 2, n, tied):
        _restore(plan, snap)
        return False
    return True


def _absorb(plan: Plan, k: int, n: int, tied: frozenset[int]) -> bool:
    """Take n frames back out of a later standing fill (see below); whether that was done (or
    nothing but standing comes after k: a later end harms nobody)."""
    if n <= 0:
        return True
    fps = plan.fps
    # the first standing fill long enough, not past a segment tied to another character's
    # (a meeting, a face, a follow): those keep their times against the others'
    for j in range(k, len(plan.segments) - 1):  # not the last: _repad sets it
        s = plan.segments[j]
        if id(s) in tied:
            break
        frames = int(round((s.end_s - s.start_s) * fps))
        if s.action == "stand" and s.duration_source == "fill" and frames > n:
            s.end_s = (int(round(s.end_s * fps)) - n) / fps
            _shift(plan, j + 1, -n)
            return True
    last = plan.segments[-1]
    return k >= len(plan.segments) - 1 or all(
        x.action == "stand" and x.duration_source == "fill" for x in plan.segments[k:]) or (
        k == len(plan.segments) - 1 and last.action == "stand")


Snapshot = tuple[list[Segment], list[tuple[float, float, int, list, list, float | None]], float]


def _snapshot(plan: Plan) -> Snapshot:
    """What a fix changes (the segment list, times, paths): to put back a fix that fails."""
    return (list(plan.segments), [(x.start_s, x.end_s, x.index, x.path, x.facing, x.speed_mps) for x in plan.segments],
            plan.duration_s)


def _restore(plan: Plan, snap: Snapshot) -> None:
    segs, saved, duration = snap
    plan.segments[:] = segs
    for x, (a, b, i, path, facing, speed) in zip(segs, saved, strict=True):
        x.start_s, x.end_s, x.index, x.path, x.facing, x.speed_mps = a, b, i, path, facing, speed
    plan.duration_s = duration


def _repad(plans: dict[str, Plan]) -> None:
    """Every track ends when the last one does: its standing fill at the end made longer or
    shorter, or one added."""
    fps = next(iter(plans.values())).fps
    end = max(int(round(p.duration_s * fps)) for p in plans.values())
    for p in plans.values():
        last = p.segments[-1]
        have = int(round(last.end_s * fps))
        if have == end:
            continue
        start = int(round(last.start_s * fps))
        if last.action == "stand" and last.duration_source == "fill" and end > start:
            last.end_s = end / fps
        elif have < end:
            p.segments.append(Segment.model_construct(
                index=len(p.segments), text="stand", kind="action", action="stand", gait=None, style=None,
                start_s=have / fps, end_s=end / fps, location=last.location if last.kind == "action" else None,
                path=[list(last.path[-1])], facing=[last.facing[-1]], speed_mps=None, duration_source="fill",
                source=None, story_span=None, layer=None))
        p.duration_s = p.segments[-1].end_s
