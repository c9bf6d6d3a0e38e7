"""Hips apart at every plan frame: every character's S(t) sampled (the one plan sampler,
sampling.plan_positions_at) at every frame; where two come closer than SPACING_MARGIN_M (a
margin over proto.v1.cast.MIN_HIP_SEPARATION_M for the generated motion's drift), one of them
gives way: the one walking (the later to set off, when both are) waits before its walk, or,
when the other stands still all along the walk, routes around them (a round obstacle where
they stand, the same path planner); when both walk the same way (a meeting's two walks), one
routes clear of the other's way through the close passage; when a walk cannot go round the
one standing (a wander that ends where it began), that one steps aside. A fix is kept only where it takes
the two further apart there (a wait the other waits through too helps nothing).

A wait or a longer walk is taken back out of a later standing 'fill' of the same character
where there is one, so later meetings keep their times; where there is none before the
character's next tie (a meeting, a walk to someone, a face, a follow, a wait for someone), the
tie moves later with it (Ties.later): every other character stands as long at its first
standing moment from then on, or before its own side of a tie that moves, so meetings still
end on one frame and the rest of the story keeps its timing, that much later. Fixes that need
no such move are tried first. Every track then ends with the last one.

Segments are changed in place (and new ones inserted): the interactions hold them by identity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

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
TRAIL_STEP_M = 0.6  # round obstacles along a walking character's way this far apart (they overlap)
MAX_TRAIL = 20  # at most this many of them
MAX_AVOIDED = 60  # round obstacles one walk is routed around, at most
MOVE_ON_S = 3.0  # a standing character who moves on within this is waited for, not walked around
END_REACH_M = SPACING_MARGIN_M + 0.05 + 1e-6  # someone this near a walk's start or end is not routed around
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


def _between(plan: Plan, lo: int, hi: int) -> np.ndarray:
    """(hi - lo, 2): the plan's ground position at frames lo..hi - 1 (as _row's), sampled from
    the segments there only (a long plan's other paths are not read)."""
    fps = plan.fps
    first, last = _active(plan, lo), _active(plan, hi)
    part = Plan.model_construct(version="v1", scene=plan.scene, fps=fps, duration_s=plan.duration_s,
                                backend=plan.backend, start_position=plan.start_position,
                                start_facing=plan.start_facing, segments=plan.segments[first:last + 1], warnings=[])
    times = np.minimum(np.arange(lo, hi), int(round(plan.duration_s * fps))) / fps
    return plan_positions_at(part, times)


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
    tied = Ties(plans, ties)
    rows = {n: _row(plans[n]) for n in names}  # each character's positions; only a changed one is sampled again
    for _ in range(MAX_FIXES):
        width = max(len(r) for r in rows.values())
        pos = np.stack([np.concatenate([r, np.repeat(r[-1:], width - len(r), axis=0)]) for r in rows.values()])
        hit = _first_conflict(plans, names, pos, hopeless)
        if hit is None:
            break
        f, a, b = hit
        tied.moved.clear()
        changed = _give_way(plans, names, pos, f, a, b, waited, clearance_m, scene, fps, tied)
        if changed is None:
            sa, sb = (plans[names[c]].segments[_active(plans[names[c]], f)] for c in (a, b))
            hopeless.add((id(sa), id(sb)))
        else:
            for n in {names[changed], *tied.moved}:
                rows[n] = _row(plans[n])
    _repad(plans)
    sep, f, a, b = min_separation(plans)
    if sep < SPACING_MARGIN_M:
        names = list(plans)
        notes.append(f"{names[a]} and {names[b]} come {sep:.2f} m close at {f / fps:.2f} s (the plan keeps "
                     f"{SPACING_MARGIN_M} m where a wait or a detour can).")
    return plans, notes


class Ties:
    """The segments tied to another character's (`id(segment) in ties`: a later fill is not taken
    from past them) and what must move together when one of them moves later (`later`).

    Each tie pairs its segment with the other's: a meeting's two walks, a wait and what it waits
    for, and for a walk to someone, a face or a follow (whose Tie names no segment of the
    other's) the one the other is in when it happens (where they stand on arrival)."""

    def __init__(self, plans: dict[str, Plan], ties: list[Tie]) -> None:
        self.plans = plans
        self.ids = frozenset(id(x) for t in ties for x in (t.segment, t.other_segment) if x is not None)
        self.owner = {id(p): n for n, p in plans.items()}
        self.moved: set[str] = set()  # characters `later` changed since the caller last cleared it
        self.avoid: dict[int, list[np.ndarray]] = {}  # id(walk) -> the points it was routed around
        self.stretch = True  # whether `later` may move the rest of the story (else it refuses)
        self.routes: dict[tuple, Route | None] = {}  # _reroute's routes by their ends and whom they avoid
        self.pairs: list[tuple[str, Segment, str, Segment]] = []
        for t in ties:
            if t.segment is None or t.other not in plans:
                continue
            other = t.other_segment
            if other is None:
                plan = plans[t.other]
                at = t.segment.end_s if t.kind == "walk_to" else t.segment.start_s
                other = plan.segments[_active(plan, int(round(at * plan.fps)))]
            self.pairs.append((t.character, t.segment, t.other, other))

    def __contains__(self, key: object) -> bool:
        return key in self.ids

    def later(self, plan: Plan, first: Segment, start_frame: int, n: int) -> bool:
        """`plan` has moved `first` and everything after it n frames later (a wait before it,
        or a longer walk), its ties with it. Every other character stands n frames longer at its
        first standing moment (a standing fill, or between two segments) from `start_frame` on,
        or at the start of a tied segment of its own where a tie must move with the moved side;
        whether that could be done (False: nothing changed)."""
        if not self.stretch:
            return False
        me = self.owner[id(plan)]
        index = {n_: {id(s): i for i, s in enumerate(p.segments)} for n_, p in self.plans.items()}
        mine = index[me][id(first)]
        fps = plan.fps
        at = {o: _pause_frame(p, start_frame) for o, p in self.plans.items() if o != me}

        def moves(name: str, seg: Segment) -> bool:
            if name == me:
                return index[me].get(id(seg), -1) >= mine
            return int(round(seg.start_s * fps)) >= at[name]

        changed = True
        while changed:
            changed = False
            for a, sa, b, sb in self.pairs:
                if id(sa) not in index[a] or id(sb) not in index[b]:
                    continue
                for x, sx, y, sy in ((a, sa, b, sb), (b, sb, a, sa)):
                    if moves(x, sx) and not moves(y, sy):
                        if y == me:
                            return False  # a tie that moves for the other side only
                        at[y] = int(round(sy.start_s * fps))
                        changed = True
        for o, f in at.items():
            _stand_at(self.plans[o], f, n)
            self.moved.add(o)
        return True


def _pause_frame(plan: Plan, frame: int) -> int:
    """The first frame from `frame` on where the character stands (in a standing fill, or
    between two segments); the plan's end when there is none."""
    fps = plan.fps
    for s in plan.segments:
        a, b = int(round(s.start_s * fps)), int(round(s.end_s * fps))
        if b <= frame:
            continue
        if _is_fill(s):
            return max(a, frame)
        if a >= frame:
            return a
    return int(round(plan.duration_s * fps))


def _stand_at(plan: Plan, frame: int, n: int) -> None:
    """The character stands n frames longer at `frame` (in a standing fill there, or a new one
    between two segments); everything after it moves n later."""
    fps = plan.fps
    for k, s in enumerate(plan.segments):
        a, b = int(round(s.start_s * fps)), int(round(s.end_s * fps))
        if _is_fill(s) and a <= frame <= b:
            s.end_s = (b + n) / fps
            _shift(plan, k + 1, n)
            return
        if a >= frame:
            _stand_before(plan, k, a, n)
            return
    # at or after the end: _repad stands it as long as the others


def _is_fill(s: Segment) -> bool:
    """A standing fill the planner made (a wait, the time between segments): its length is free."""
    return s.action == "stand" and s.duration_source == "fill"


def _stand_before(plan: Plan, k: int, start: int, n: int) -> int:
    """n frames more standing right before segment k (the fill before it made longer, a wait
    already there, else a new one from frame `start`), the rest n later; segment k's index now."""
    prev = plan.segments[k - 1] if k > 0 else None
    if prev is not None and _is_fill(prev):
        prev.end_s = (int(round(prev.end_s * plan.fps)) + n) / plan.fps
        _shift(plan, k, n)
        return k
    plan.segments.insert(k, _idle(plan, k, start, n))
    _shift(plan, k + 1, n)
    return k + 1


def _idle(plan: Plan, k: int, start: int, n: int) -> Segment:
    """A standing fill of n frames from frame `start`, where segment k (not yet moved) sets off."""
    seg, prev = plan.segments[k], plan.segments[k - 1] if k > 0 else None
    return Segment.model_construct(
        index=k, text="stand", kind="action", action="stand", gait=None, style=None, start_s=start / plan.fps,
        end_s=(start + n) / plan.fps, location=prev.location if prev is not None and prev.kind == "action" else None,
        path=[list(seg.path[0])], facing=[prev.facing[-1] if prev is not None else seg.facing[0]], speed_mps=None,
        duration_source="fill", source=None, story_span=None, layer=None)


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
              tied: Ties) -> int | None:
    """One fix for the conflict at frame f between characters a and b: the one it changed, or
    None when nothing helps. Fixes whose time comes out of a later fill are tried first, then
    those that move the rest of the story later (Ties.later)."""
    for stretch in (False, True):
        tied.stretch = stretch
        changed = _fix(plans, names, pos, f, a, b, waited, clearance_m, scene, fps, tied)
        if changed is not None:
            return changed
    return None


def _fix(plans: dict[str, Plan], names: list[str], pos: np.ndarray, f: int, a: int, b: int,
         waited: dict[int, int], clearance_m: float, scene: Scene, fps: float, tied: Ties) -> int | None:
    """_give_way's one try: a step aside, a detour or a wait, the first that helps."""
    segs = {c: _active(plans[names[c]], f) for c in (a, b)}
    movers = [c for c in (a, b) if _moving(plans[names[c]].segments[segs[c]])]
    if not movers:  # both standing: the one who came later steps aside
        later = sorted((a, b), key=lambda c: -_arrived(plans[names[c]], f))
        return next((c for c in later if _step_aside(plans[names[c]], f, pos[b if c == a else a, f], clearance_m,
                                                    scene, tied)), None)
    # who has begun to give way goes on doing so (no turns at waiting); else the later to set off
    movers.sort(key=lambda c: (-waited.get(id(plans[names[c]].segments[segs[c]]), 0),
                               -plans[names[c]].segments[segs[c]].start_s))
    # first what waits or walks around someone standing (for either of them), then the rest
    # (order, who, the other, frames close, segment, fix, frames waited)
    tries: list[tuple[int, int, int, int, Segment, Callable[[], bool], int]] = []
    for c in movers:
        other = b if c == a else a
        plan = plans[names[c]]
        k = segs[c]
        seg = plan.segments[k]
        close = np.hypot(*(pos[c, f:] - pos[other, f:]).T) < SPACING_MARGIN_M
        run = int(np.argmin(close)) if not close.all() else len(close)
        # the other stays where they are through the close passage and a while after: waiting
        # for them to go cannot help, a detour can
        stays = np.ptp(pos[other, f:f + run + 1], axis=0).max() < 0.05
        still = stays and np.ptp(pos[other, f:f + run + int(MOVE_ON_S * fps) + 1], axis=0).max() < 0.05
        lo, hi = int(round(seg.start_s * fps)), int(round(seg.end_s * fps))
        standing = [pos[o, lo] for o in range(len(pos)) if o != c and o != other
                    and np.ptp(pos[o, lo:hi + 1], axis=0).max() < 0.05]
        detour = partial(_detour, plan, k, [pos[other, f], *standing], clearance_m, scene, tied)
        if still:
            tries.append((0, c, other, run, seg, detour, 0))
        if waited.get(id(seg), 0) < MAX_WAIT_S * fps:
            # wait for them to pass: at most until their walk ends (then a detour, if needed)
            theirs = plans[names[other]].segments[_active(plans[names[other]], f)]
            left = int(round(theirs.end_s * fps)) - f if _moving(theirs) else run
            n = max(int(round(WAIT_STEP_S * fps)), min(run, left + int(round(WAIT_STEP_S * fps))))
            tries.append((0, c, other, run, seg, partial(_insert_idle, plan, k, n, tied, f + run), n))
        # waiting does not let them pass (they wait too, or stay): around them, where they stand
        if stays and not still:
            tries.append((1, c, other, run, seg, detour, 0))
        if not stays:  # walking the same way (a meeting's two walks): clear of their way through the passage
            way = [*_trail(pos[other, f:f + run + 1]), *standing]
            tries.append((1, c, other, run, seg, partial(_off_their_way, plan, k, way, clearance_m, scene, tied), 0))
        elif other not in movers and _loop(seg):  # a wander cannot go round them (no route to plan): they step aside
            stander = plans[names[other]]
            tries.append((2, other, c, run, stander.segments[segs[other]],
                          partial(_step_aside, stander, f, pos[c, f], clearance_m, scene, tied,
                                  pos[c, lo:hi + 1]), 0))
    for _, c, other, run, seg, fix, n in sorted(tries, key=lambda t: t[0]):
        if _helps(plans, tied, pos, f, run, names[c], names[other], seg, fix):
            if n:
                waited[id(seg)] = waited.get(id(seg), 0) + n
            return c
    return None


def _loop(seg: Segment) -> bool:
    """Whether a walk goes nowhere in particular (timed, not to a place: a wander, "runs for ten
    seconds") or ends about where it began (a walk round): no route to plan again."""
    return seg.duration_source != "path" or bool(
        np.hypot(*(np.asarray(seg.path[-1]) - np.asarray(seg.path[0]))) < SPACING_MARGIN_M)


def _off_their_way(plan: Plan, k: int, points: list[np.ndarray], clearance_m: float, scene: Scene,
                   tied: Ties) -> bool:
    """Route segment k clear of `points` (someone's way, where others stand), leaving out those
    by its own ends (same end points)."""
    path = np.asarray(plan.segments[k].path, dtype=np.float64)
    near = _clear_of_ends(path[0], path[-1], points)
    return bool(near) and _reroute(plan, k, path[0], path[-1], near, clearance_m, scene, tied)


def _trail(points: np.ndarray) -> list[np.ndarray]:
    """Points along a stretch of someone's way, TRAIL_STEP_M apart (at most MAX_TRAIL of them):
    round obstacles there overlap into a wall another's route keeps clear of."""
    keep = [points[0]]
    for p in points[1:]:
        if np.hypot(*(p - keep[-1])) >= TRAIL_STEP_M:
            keep.append(p)
    if not np.allclose(keep[-1], points[-1]):
        keep.append(points[-1])
    step = max(1, math.ceil(len(keep) / MAX_TRAIL))
    return [np.asarray(p) for p in keep[::step]]


def _helps(plans: dict[str, Plan], tied: Ties, pos: np.ndarray, f: int, run: int, me: str, other: str,
           seg: Segment, fix: Callable[[], bool]) -> bool:
    """Whether `fix` (a wait or a detour of `me`'s segment `seg`) could be made and takes the two
    further apart over the close passage from frame f (run frames, as long again as the fix
    delays `seg`'s end); a fix that does not is undone (the other waits too, or stays in the way)."""
    names = list(plans)
    i, j = names.index(me), names.index(other)
    fps = plans[me].fps
    end0 = int(round(seg.end_s * fps))
    snaps = [(p, _snapshot(p)) for p in plans.values()]
    avoid = dict(tied.avoid)
    if not fix():
        return False
    stop = f + run + max(0, int(round(seg.end_s * fps)) - end0) + 1
    before = float(np.hypot(*(pos[i, f:f + run + 1] - pos[j, f:f + run + 1]).T).min())
    after = float(np.hypot(*(_between(plans[me], f, stop) - _between(plans[other], f, stop)).T).min())
    if after >= SPACING_MARGIN_M or after > before + 0.01:
        return True
    for p, snap in snaps:
        _restore(p, snap)
    tied.avoid = avoid
    return False


def _detour(plan: Plan, k: int, people: list[np.ndarray], clearance_m: float, scene: Scene,
            tied: Ties) -> bool:
    """Route segment k around the people standing at `people` (the first is the one in the way;
    same end points); later segments move by the change in its length."""
    path = np.asarray(plan.segments[k].path, dtype=np.float64)
    if not _clear_of_ends(path[0], path[-1], people[:1]):
        return False  # they stand where the walk starts or ends: a wait, or another end (_step_aside)
    people = _clear_of_ends(path[0], path[-1], people)
    return _reroute(plan, k, path[0], path[-1], people, clearance_m, scene, tied)


def _clear_of_ends(start: np.ndarray, end: np.ndarray, points: list[np.ndarray]) -> list[np.ndarray]:
    """The `points` at least END_REACH_M from both `start` and `end` (2,) of a walk."""
    return [p for p in points if min(np.hypot(*(start - p)), np.hypot(*(end - p))) >= END_REACH_M]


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
             clearance_m: float, scene: Scene, tied: Ties) -> bool:
    """Segment k (locomotion) planned again from `start` to `end` around round obstacles where
    `people` stand, at its speed; later segments move by the change in its length."""
    seg = plan.segments[k]
    # and around whom it was routed before: a second detour must not walk into the first one's
    kept = _clear_of_ends(start, end, tied.avoid.get(id(seg), []))
    people = [*kept, *people][-MAX_AVOIDED:]
    key = (tuple(np.round(start, 4)), tuple(np.round(end, 4)), tuple(tuple(np.round(p, 4)) for p in people),
           round(float(seg.facing[0]), 2))
    if key not in tied.routes:  # the same detour is tried again where moving the story later is allowed
        tied.routes[key] = _route(start, end, people, seg.facing[0], clearance_m, scene)
    route = tied.routes[key]
    if route is None:
        return False
    snap = _snapshot(plan)
    if not _apply(plan, k, route, tied):
        _restore(plan, snap)
        return False
    tied.avoid[id(seg)] = people
    return True


def _apply(plan: Plan, k: int, route: Route, tied: Ties) -> bool:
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
    start = int(round(seg.start_s * fps))
    seg.end_s = (start + n_new) / fps
    if seg.speed_mps is not None:
        seg.speed_mps = round(length * fps / n_new, 4)
    if n_new < n_old:  # shorter: it sets off later and arrives when it did (its ties keep their times)
        seg.start_s = (start + n_old - n_new) / fps
        seg.end_s = (start + n_old) / fps
        prev = plan.segments[k - 1] if k > 0 else None
        if prev is not None and _is_fill(prev):
            prev.end_s = seg.start_s
        else:
            plan.segments.insert(k, _idle(plan, k, start, n_old - n_new))
        _shift(plan, k, 0)
        return True
    _shift(plan, k + 1, n_new - n_old)
    if n_new == n_old:
        return True
    n = n_new - n_old
    return (id(seg) not in tied and _absorb(plan, k + 1, n, tied)) or tied.later(plan, seg, start + n_old, n)


def _step_aside(plan: Plan, f: int, other: np.ndarray, clearance_m: float, scene: Scene,
                tied: Ties, way: np.ndarray | None = None) -> bool:
    """Two standing too close: the walk that brought this character here ends elsewhere (a spot
    SPACING_MARGIN_M + 0.1 m from the other, the nearest free one around where it stood), it
    stands there until it walks on, and its next walk sets off from there. `way` (N, 2): the
    other is walking there (a wander): the spot is that far from all of it, nearest where it stood."""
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
    turns = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
    if way is None:
        cand = [other + r * np.array([math.sin(math.radians(first + d)), math.cos(math.radians(first + d))])
                for d in turns]
    else:
        cand = [p for m in (1.0, 1.5, 2.0, 3.0) for d in turns
                if np.min(np.hypot(*(way - (p := here + m * r * np.array(
                    [math.sin(math.radians(first + d)), math.cos(math.radians(first + d))]))).T)) >= r]
    cand.sort(key=lambda p: float(np.hypot(*(p - here))))
    if not cand:
        return False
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
    snaps = {id(p): (p, _snapshot(p)) for p in tied.plans.values()}  # Ties.later may move the others
    between = plan.segments[walk + 1:j]
    ok = _apply(plan, walk, there, tied)
    for x in between:
        x.path = [[round(float(spot[0]), 4), round(float(spot[1]), 4)]]
    if on is not None:
        ok = ok and _apply(plan, next(i for i, x in enumerate(plan.segments) if x is nxt), on, tied)
    if not ok:
        for p, snap in snaps.values():
            _restore(p, snap)
        tied.moved.clear()
    return ok


def _shift(plan: Plan, k: int, n: int) -> None:
    fps = plan.fps
    for i in range(k, len(plan.segments)):
        s = plan.segments[i]
        s.index = i
        s.start_s = (int(round(s.start_s * fps)) + n) / fps
        s.end_s = (int(round(s.end_s * fps)) + n) / fps
    plan.duration_s = plan.segments[-1].end_s


def _insert_idle(plan: Plan, k: int, n: int, tied: Ties, until: int | None = None) -> bool:
    """A standing wait of n frames before segment k, where that segment starts, taken back out
    of a later fill, or else moving the rest of the story later (Ties.later: the others stand
    as long from frame `until` on, where given: the passage they are let through); False (and
    nothing changed) when neither can be done."""
    snap = _snapshot(plan)
    seg = plan.segments[k]
    fps = plan.fps
    start = int(round(seg.start_s * fps))
    after = _stand_before(plan, k, start, n) + 1
    # a tied segment itself moves with its tie; else the time comes out of a later fill if one is free
    if (id(seg) not in tied and _absorb(plan, after, n, tied)) or tied.later(plan, seg, max(start, until or 0), n):
        return True
    _restore(plan, snap)
    return False


def _absorb(plan: Plan, k: int, n: int, tied: Ties) -> bool:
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
        if _is_fill(s) and frames > n:
            s.end_s = (int(round(s.end_s * fps)) - n) / fps
            _shift(plan, j + 1, -n)
            return True
    last = plan.segments[-1]
    return k >= len(plan.segments) - 1 or all(
        _is_fill(x) for x in plan.segments[k:]) or (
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
        if _is_fill(last) and end > start:
            last.end_s = end / fps
        elif have < end:
            p.segments.append(Segment.model_construct(
                index=len(p.segments), text="stand", kind="action", action="stand", gait=None, style=None,
                start_s=have / fps, end_s=end / fps, location=last.location if last.kind == "action" else None,
                path=[list(last.path[-1])], facing=[last.facing[-1]], speed_mps=None, duration_source="fill",
                source=None, story_span=None, layer=None))
        p.duration_s = p.segments[-1].end_s
