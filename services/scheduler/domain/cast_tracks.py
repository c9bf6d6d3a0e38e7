"""One character's track while a cast is laid out: its own Timeline (the single-character
planner, from the character's start), plus what the cast planner needs around it: standing
idle until a time, a place of its own added to its scene (a point near another character),
a trial lay-out that is undone, and its position at any time so far (the one plan sampler)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from proto.v1.plan import Plan, Scene, SceneLocation, SceneStart, Segment
from services.scheduler.domain.geometry import heading_deg
from services.scheduler.domain.obstacles import obstacle_set
from services.scheduler.domain.paths import SceneGraph
from services.scheduler.domain.reachability import position_problems
from services.scheduler.domain.sampling import plan_position_at, plan_positions_at
from services.scheduler.domain.steps import Step
from services.scheduler.domain.timeline import Timeline

SYNTHETIC_PREFIX = "@cast"  # locations added to a character's scene; never in a result
START_SPACING_M = 1.5  # characters start this far apart (and line up this far apart at a shared place)


@dataclass
class Track:
    """A character's Timeline and its scene (start = the character's start)."""

    name: str
    scene: Scene
    timeline: Timeline
    clearance_m: float
    reader_warnings: list[str] = field(default_factory=list)
    real: dict[str, str | None] = field(default_factory=dict)  # added location -> the scene place it stands for
    _plan_cache: tuple[int, Plan] | None = None
    _copies: dict[int, tuple[tuple[int, int, int, float, float], Segment]] = field(default_factory=dict)
    _extra: int = 0

    @property
    def fps(self) -> float:
        return self.timeline.fps

    @property
    def frame(self) -> int:
        return self.timeline.frame

    @property
    def pos(self) -> np.ndarray:
        return self.timeline.pos

    def idle(self, nframes: int, facing: float | None = None, source: str = "") -> Segment | None:
        """Stand where the character is for `nframes` (waiting on the others), facing `facing`
        (degrees) or as it does."""
        if nframes <= 0:
            return None
        t = self.timeline
        if facing is not None:
            t.heading = float(facing) % 360.0
        t._emit(Step("stand", "stand", source=source), "action", "stand", nframes, t.pos[None, :].copy(),
                np.array([t.heading % 360.0]), t.place, "fill")
        return t.segments[-1]

    def idle_until(self, frame: int, facing: float | None = None, source: str = "") -> None:
        self.idle(frame - self.frame, facing, source)

    def insert_idle(self, seg: Segment, nframes: int, facing: float | None = None) -> None:
        """An idle of `nframes` just before `seg` (already laid out), which and everything after
        it move later by as much: "the earlier one waits" before setting off."""
        if nframes <= 0:
            return
        t = self.timeline
        k = next(i for i, s in enumerate(t.segments) if s is seg)
        pos = np.asarray(t._samples[k][0][0], dtype=np.float64)
        before = t._samples[k - 1][1][-1] if k > 0 else t.scene.start.facing
        face = float(before if facing is None else facing) % 360.0
        frame0 = int(round(seg.start_s * self.fps))
        idle = Segment.model_construct(
            index=k, text="stand", kind="action", action="stand", gait=None, style=None,
            start_s=frame0 / self.fps, end_s=(frame0 + nframes) / self.fps, location=t.segments[k - 1].location
            if k > 0 and t.segments[k - 1].kind == "action" else None, path=[], facing=[], speed_mps=None,
            duration_source="fill", source=None, story_span=None, layer=None)
        t.segments.insert(k, idle)
        t._samples.insert(k, (pos[None, :], np.array([face])))
        for i in range(k + 1, len(t.segments)):
            s = t.segments[i]
            s.index = i
            a = int(round(s.start_s * self.fps)) + nframes
            b = int(round(s.end_s * self.fps)) + nframes
            s.start_s, s.end_s = a / self.fps, b / self.fps
        t.frame += nframes
        self._plan_cache = None

    def place_at(self, point: np.ndarray, facing: float | None = None, real: str | None = None) -> str:
        """A location of this character's scene at `point` (its graph rebuilt): the name to go to;
        `real`: the scene place it is a spot of (what the plan's segments will name)."""
        self._extra += 1
        name = f"{SYNTHETIC_PREFIX}.{self.name}.{self._extra}"
        self.real[name] = real
        loc = SceneLocation.model_construct(name=name, aliases=[], position=[float(point[0]), float(point[1])],
                                            facing=facing)
        scene = self.scene.model_copy(update={"locations": [*self._kept_locations(), loc]})
        self._use_scene(scene)
        return name

    def _kept_locations(self) -> list[SceneLocation]:
        """The scene's locations without the added ones nothing refers to any more (the graph's
        cost grows with them); the timeline's node numbers are renumbered to match."""
        t = self.timeline
        locs = self.scene.locations
        used = {n for n in [t.node, *t.history] if n is not None and n > 0}
        keep = [i for i, loc in enumerate(locs)
                if not loc.name.startswith(SYNTHETIC_PREFIX) or i + 1 in used or loc.name == t.place]
        if len(keep) == len(locs):
            return list(locs)
        new_node = {0: 0} | {i + 1: k + 1 for k, i in enumerate(keep)}
        t.history = [new_node[n] for n in t.history]
        t.node = None if t.node is None else new_node[t.node]
        self.unreachable_reset()
        return [locs[i] for i in keep]

    def unreachable_reset(self) -> None:
        """Location numbers changed: the scene's own unreachable places keep theirs (they come
        first), added ones never are."""
        real = sum(not loc.name.startswith(SYNTHETIC_PREFIX) for loc in self.scene.locations)
        self.timeline.unreachable = {i: why for i, why in self.timeline.unreachable.items() if i < real}

    def _use_scene(self, scene: Scene) -> None:
        self.scene = scene
        t = self.timeline
        t.scene, t.graph = scene, SceneGraph.build(scene, self.clearance_m)
        t.names = [loc.name for loc in scene.locations]

    def free(self, point: np.ndarray) -> bool:
        """Whether a character may stand at `point` (inside the bounds, clear of obstacles)."""
        return position_problems(np.asarray([point], dtype=np.float64), obstacle_set(self.scene),
                                 self.clearance_m)[0] is None

    def go_to(self, step: Step, name: str) -> None:
        self.timeline.go(step, SceneGraph.location_node(self.timeline.names.index(name)), name)
        self._plan_cache = None

    def trial_frames(self, step: Step, name: str) -> int:
        """Frames a walk to location `name` would take from here (laid out, then undone)."""
        t = self.timeline
        saved = (len(t.segments), len(t._samples), t.frame, t.pos.copy(), t.node, t.place, t.heading,
                 len(t.history), len(t.warnings))
        try:
            self.go_to(step, name)
            return t.frame - saved[2]
        finally:
            n_seg, n_samp, t.frame, t.pos, t.node, t.place, t.heading, n_hist, n_warn = saved
            del t.segments[n_seg:], t._samples[n_samp:], t.history[n_hist:], t.warnings[n_warn:]
            self._plan_cache = None
            self._copies.clear()  # the undone segments' ids may be reused

    def plan_so_far(self) -> Plan | None:
        """The track laid out so far as a Plan (for the plan sampler); None when empty."""
        t = self.timeline
        if not t.segments:
            return None
        if self._plan_cache is not None and self._plan_cache[0] == id(t.segments[-1]) + t.frame:
            return self._plan_cache[1]
        segs = []
        for seg, (p, f) in zip(t.segments, t._samples, strict=True):
            key = (id(seg), id(p), id(f), seg.start_s, seg.end_s)
            hit = self._copies.get(id(seg))
            if hit is None or hit[0] != key:  # converted once per segment, not per question
                hit = (key, seg.model_copy(update={"path": np.asarray(p).tolist(), "facing": np.asarray(f).tolist()}))
                self._copies[id(seg)] = hit
            segs.append(hit[1])
        plan = Plan.model_construct(version="v1", scene=self.scene.name, fps=t.fps, duration_s=t.frame / t.fps,
                                    backend="rules", start_position=list(self.scene.start.position),
                                    start_facing=self.scene.start.facing, segments=segs, warnings=[])
        self._plan_cache = (id(t.segments[-1]) + t.frame, plan)
        return plan

    def position_at(self, t_s: float) -> np.ndarray:
        """Where the character is at t_s: on its track so far, else where the track ends."""
        plan = self.plan_so_far()
        if plan is None or t_s >= plan.duration_s:
            return self.pos.copy()
        s = plan_position_at(plan, t_s)
        return np.array([s.x, s.z])

    def positions_at(self, times: np.ndarray) -> np.ndarray:
        """(N, 2): where the character is at each of `times` (seconds), as `position_at`."""
        plan = self.plan_so_far()
        t = np.asarray(times, dtype=np.float64)
        if plan is None:
            return np.repeat(self.pos[None, :], len(t), axis=0)
        out = plan_positions_at(plan, t)
        out[t >= plan.duration_s] = self.pos
        return out

    def face(self, point: np.ndarray) -> float | None:
        """Facing (degrees) from here toward `point`; None when standing on it."""
        d = np.asarray(point) - self.pos
        if float(np.hypot(d[0], d[1])) < 1e-6:
            return None
        return float(heading_deg(np.array([d[0]]), np.array([d[1]]))[0]) % 360.0

    def face_last(self, point: np.ndarray) -> None:
        """Turn the last action segment (just laid out) toward `point`."""
        t = self.timeline
        f = self.face(point)
        if f is None or not t.segments or t.segments[-1].kind != "action":
            return
        p, _ = t._samples[-1]
        t._samples[-1] = (p, np.array([f]))
        t.heading = f
        self._plan_cache = None


def facing_between(a: np.ndarray, b: np.ndarray) -> float:
    """Facing (degrees, 0 = +Z, 90 = +X) from a toward b."""
    return math.degrees(math.atan2(float(b[0] - a[0]), float(b[1] - a[1]))) % 360.0


def spread_starts(scene: Scene, names: list[str], clearance_m: float,
                  spacing_m: float = START_SPACING_M) -> dict[str, SceneStart]:
    """Each character's start: Scene.starts where it names them (any case), else spread near
    `scene.start` (in a line abreast across its facing, then rings further out), at least
    `spacing_m` from every other start, inside the bounds and clear of obstacles."""
    given = {k.lower(): v for k, v in (scene.starts or {}).items()}
    out: dict[str, SceneStart] = {n: given[n.lower()] for n in names if n.lower() in given}
    obs = obstacle_set(scene)
    base = np.asarray(scene.start.position, dtype=np.float64)
    face = math.radians(scene.start.facing)
    side = np.array([math.cos(face), -math.sin(face)])  # the start's right, on the ground
    candidates = [base]
    for ring in range(1, 4):  # a line abreast first: nobody starts in front of another
        candidates += [base + side * spacing_m * ring, base - side * spacing_m * ring]
    for ring in range(1, 8):
        r = spacing_m * ring
        candidates += [base + side * r, base - side * r]
        for k in range(8 * ring):
            a = 2 * math.pi * k / (8 * ring)
            candidates.append(base + r * np.array([math.sin(a), math.cos(a)]))
    cand = np.asarray(candidates)
    ok = np.asarray([p is None for p in position_problems(cand, obs, clearance_m)])
    for n in names:
        if n in out:
            continue
        taken = np.asarray([s.position for s in out.values()], dtype=np.float64).reshape(-1, 2)
        for p, good in zip(cand, ok, strict=True):
            if good and (len(taken) == 0 or np.min(np.hypot(*(taken - p).T)) >= spacing_m - 1e-9):
                out[n] = SceneStart(position=[round(float(p[0]), 4), round(float(p[1]), 4)],
                                    facing=scene.start.facing)
                break
        else:
            out[n] = scene.start  # nowhere free near the start: the spacing pass keeps them apart
    return out
