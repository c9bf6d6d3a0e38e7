"""Steps -> timed segments: path planning, speeds, durations, facing, frame-aligned times."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np

from proto.v1.plan import Scene, Segment, SegmentLayer
from services.scheduler.domain.errors import InvalidDuration, PlanTooLarge, UnreachableLocation
from services.scheduler.domain.geometry import heading_deg, inside_bounds, segments_clearance
from services.scheduler.domain.open_vocabulary import DEFAULT_OPEN_ACTION_S
from services.scheduler.domain.paths import (
    SceneGraph,
    arc_lengths,
    path_length,
    resample,
    smooth,
    turn_arc,
    wander_loop,
)
from services.scheduler.domain.reachability import unreachable_error
from services.scheduler.domain.relative_moves import (
    CIRCLE_RADIUS_M,
    blocker,
    fitting_arc,
    free_length,
    straight,
)
from services.scheduler.domain.speeds import SpeedTable, travel_time_s
from services.scheduler.domain.steps import Step
from services.scheduler.domain.vocabulary import (
    BASE_SPEED_MPS,
    DEFAULT_ACTION_S,
    DEFAULT_MOVE_S,
    DEFAULT_STAND_S,
    DEFAULT_WANDER_S,
    FACING_OFFSET_DEG,
    GAIT_OF,
    TURN_DEG,
    segment_text,
)

Kind = Literal["locomotion", "action"]
ROUTE_EASE_S = 0.5  # a routed forward move turns back to its heading over its last this many seconds
Source = Literal["story", "path", "default", "fill"]


def _ease_to(facing: np.ndarray, target_deg: float, nsamples: int) -> np.ndarray:
    """(N,) `facing` turned over its last `nsamples` samples, the shorter way, so that it ends at
    `target_deg` (degrees)."""
    k = min(nsamples, len(facing) - 1)
    if k <= 0:
        return facing
    delta = ((target_deg - facing[-1] + 180.0) % 360.0) - 180.0
    ramp = np.zeros(len(facing))
    ramp[-k:] = np.linspace(0.0, 1.0, k + 1)[1:]
    return np.mod(facing + ramp * delta, 360.0)


def _facings(samples: np.ndarray, start_heading: float, offset: float) -> np.ndarray:
    """(N,) facing per sample: travel direction (+ offset), held where the path is still."""
    d = np.zeros_like(samples)
    d[:-1] = samples[1:] - samples[:-1]
    if len(samples) > 1:
        d[-1] = d[-2]
    moving = np.linalg.norm(d, axis=1) > 1e-6
    ang = heading_deg(d[:, 0], d[:, 1])
    if moving.all():  # the usual case: nothing to hold
        return np.mod(ang + offset, 360.0)
    idx = np.where(moving, np.arange(len(samples)), -1)
    idx = np.maximum.accumulate(idx)
    first = np.argmax(moving) if moving.any() else len(samples)
    out = np.where(idx >= 0, ang[np.maximum(idx, 0)], start_heading - offset)
    if first < len(samples):
        out[:first] = ang[first]
    return np.mod(out + offset, 360.0)


class Timeline:
    """Mutable state while steps are laid out in time."""

    def __init__(self, scene: Scene, graph: SceneGraph, fps: float, max_plan_s: float,
                 max_segments: int, speeds: SpeedTable | None = None,
                 unreachable: dict[int, str] | None = None) -> None:
        self.scene, self.graph, self.fps = scene, graph, fps
        self.speeds = speeds or SpeedTable()
        self.unreachable = unreachable or {}  # location index -> why (reachability.py)
        self.max_frames = int(round(max_plan_s * fps))
        self.max_segments = max_segments
        self.names = [loc.name for loc in scene.locations]
        self.pos = np.asarray(scene.start.position, dtype=np.float64)
        self.node: int | None = 0
        self.place: str | None = None
        self.heading = float(scene.start.facing)
        self.turned_here = False  # turned on the spot since arriving: an action keeps that facing
        self.last_move_m: float | None = None  # the last relative move's length as asked, metres
        self.history: list[int] = [0]
        self.frame = 0
        self.segments: list[Segment] = []
        self._samples: list[tuple[np.ndarray, np.ndarray]] = []  # each segment's (path, facing) until run() ends
        self.warnings: list[str] = []

    # ------------------------------------------------------------------ helpers
    def _nframes(self, seconds: float) -> int:
        return max(1, int(round(seconds * self.fps)))

    def _speed(self, action: str, style: str | None, factor: float) -> float:
        return self.speeds.gait(action, style).steady_mps * factor

    def _travel_frames(self, length_m: float, step: Step, action: str) -> int:
        # the clips take a moment to get up to speed when the character was standing
        from_rest = not self.segments or self.segments[-1].kind == "action"
        gait = self.speeds.gait(action, step.style)
        return self._nframes(travel_time_s(length_m, gait, from_rest, step.speed_factor))

    def _emit(self, step: Step, kind: Kind, action: str, nframes: int, path: np.ndarray,
              facing: np.ndarray, location: str | None, source: Source,
              speed: float | None = None) -> None:
        if len(self.segments) >= self.max_segments:
            raise PlanTooLarge(f"The plan would exceed {self.max_segments} segments.", "story")
        if self.frame + nframes > self.max_frames:
            raise InvalidDuration(
                f"The plan would last longer than {self.max_frames / self.fps:g} s.", "story")
        start, end = self.frame, self.frame + nframes
        # model_construct: the values are built here, not taken from a caller; validating
        # ~30 points per second of plan costs more than the rest of the planning (the tests
        # re-validate every plan they make). path and facing are filled in by run().
        self._samples.append((path, facing))
        self.segments.append(Segment.model_construct(
            index=len(self.segments), text=step.text or segment_text(action, step.style), kind=kind,
            action=action, gait=GAIT_OF.get(action) if kind == "locomotion" else None,  # type: ignore[arg-type]
            style=step.style, start_s=start / self.fps, end_s=end / self.fps, location=location,
            path=[], facing=[],
            speed_mps=None if speed is None else round(float(speed), 4), duration_source=source,
            source=step.source or None, story_span=None if step.span is None else list(step.span),
            layer=_layer(step.layer) if kind == "locomotion" and step.layer is not None else None,
            speed_source="story" if kind == "locomotion" and _states_speed(step) else None,
        ))
        self.frame = end

    def _polyline_to(self, target: int) -> np.ndarray | None:
        g = self.graph
        if self.node is not None:
            return g.polyline(self.node, target)
        # from a free point off the graph: through the best visible node
        p = self.pos[None, :]
        ok = segments_clearance(np.repeat(p, len(g.nodes), 0), g.nodes, g.obstacles) >= g.clearance_m - 1e-9
        cost = np.linalg.norm(g.nodes - p, axis=1) + g.distances_to(target)
        cost = np.where(ok, cost, np.inf)
        best = int(np.argmin(cost))
        if not np.isfinite(cost[best]):
            return None
        rest = g.polyline(best, target)
        return None if rest is None else np.concatenate([p, rest])

    # ------------------------------------------------------------------ steps
    def go(self, step: Step, target: int, name: str | None, source: Source | None = None) -> None:
        label = name or "the start"
        self.turned_here = False
        if target - 1 in self.unreachable:
            raise unreachable_error(self.scene, target - 1, self.unreachable[target - 1])
        if self.node != target and np.linalg.norm(self.pos - self.graph.nodes[target]) < 1e-6:
            self.node, self.place = target, name  # standing on it already (e.g. start == bench)
            self.history.append(target)
        if self.node == target:
            if step.duration_s is not None:
                self.wander(step)
            else:
                self.warnings.append(f"Already at {label}: '{step.source}' adds no movement.")
            return
        if self.node is not None:
            route = self.graph.smoothed_arc(self.node, target)
        else:
            poly = self._polyline_to(target)
            dense = None if poly is None else smooth(self.graph, poly)
            route = None if dense is None else (dense, arc_lengths(dense), path_length(dense))
        if route is None:  # from a free point off the graph (after a sidestep or a turn)
            field = "story" if name is None else f"scene.locations[{target - 1}].position"
            raise UnreachableLocation(label, field=field)
        dense, cum, length = route
        action = step.action if step.action in BASE_SPEED_MPS else "walk"
        if step.duration_s is not None:
            nframes = self._nframes(step.duration_s)
            src: Source = "story"
            # a stated duration picks the gait whose clips move at the speed it needs
            needed = length * self.fps / nframes
            chosen, note = self.speeds.fit(action, needed)
            if note is not None:
                self.warnings.append(
                    f"segment {len(self.segments)} ({segment_text(action, step.style)} to "
                    f"{label if name is None else 'the ' + name}): "
                    f"{length:.1f} m in {nframes / self.fps:g} s needs {needed:.1f} m/s; {note}.")
            action = chosen
        else:
            nframes = self._travel_frames(length, step, action)
            src = source or "path"
        actual = length * self.fps / nframes
        samples = resample(dense, nframes, cum)
        facing = _facings(samples, self.heading, FACING_OFFSET_DEG.get(action, 0.0))
        self._emit(step, "locomotion", action, nframes, samples, facing, name, src, actual)
        self.pos, self.node, self.place = samples[-1].copy(), target, name
        self.heading = float(facing[-1])
        self.history.append(target)

    def wander(self, step: Step) -> None:
        seconds = step.duration_s if step.duration_s is not None else DEFAULT_WANDER_S
        action = step.action if step.action in BASE_SPEED_MPS else "walk"
        speed = self._speed(action, step.style, step.speed_factor)
        loop = None
        if action in TURN_DEG:  # the turning walks bend a quarter turn, as their clips do
            loop = turn_arc(self.graph, self.pos, self.heading, seconds * speed, TURN_DEG[action])
        if loop is None:
            loop = wander_loop(self.graph, self.pos, self.heading, seconds * speed)
        nframes = self._nframes(seconds)
        samples = resample(loop, nframes)
        facing = _facings(samples, self.heading, FACING_OFFSET_DEG.get(action, 0.0))
        src: Source = "fill" if step.fill else (
            "story" if step.duration_s is not None else "default")
        self._emit(step, "locomotion", action, nframes, samples, facing, self.place, src,
                   path_length(loop) * self.fps / nframes)
        self.heading = float(facing[-1])
        if np.linalg.norm(samples[-1] - self.pos) > 1e-6:  # an arc ends elsewhere (a loop does not)
            self.pos, self.node, self.place = samples[-1].copy(), None, None

    def shift(self, step: Step) -> None:
        direction = {"walk-left": 90.0, "walk-right": -90.0, "walk-back": 180.0}[step.action]
        ang = math.radians(self.heading + direction)
        unit = np.array([math.sin(ang), math.cos(ang)])
        dist = step.shift_m
        while dist >= 0.3:
            end = self.pos + dist * unit
            pts = np.stack([self.pos, end])
            if self.graph.polyline_free(pts):
                break
            dist *= 0.5
        else:
            self.warnings.append(f"No room for '{step.source}'; skipped.")
            return
        nframes = (self._nframes(step.duration_s) if step.duration_s is not None
                   else self._travel_frames(dist, step, step.action))
        samples = resample(pts, nframes)
        facing = np.full(len(samples), self.heading % 360.0)
        src: Source = "story" if step.duration_s is not None else "path"
        self._emit(step, "locomotion", step.action, nframes, samples, facing, None, src,
                   dist * self.fps / nframes)
        self.pos, self.node, self.place = samples[-1].copy(), None, None

    def act(self, step: Step) -> None:
        if step.location is not None and step.location != self.place:
            walk = Step("locomotion", "walk", step.style, step.location, None, source=step.source)
            self.go(walk, SceneGraph.location_node(self.names.index(step.location)), step.location)
        seconds = step.duration_s
        if seconds is None:
            seconds = DEFAULT_ACTION_S.get(step.action, DEFAULT_OPEN_ACTION_S) * max(1, min(step.repeats, 20))
        if self.place is not None and not self.turned_here:  # "turns around and waves": as turned
            loc = self.scene.locations[self.names.index(self.place)]
            if loc.facing is not None:
                self.heading = float(loc.facing) % 360.0
        src: Source = "story" if step.duration_s is not None else "default"
        self._emit(step, "action", step.action, self._nframes(seconds), self.pos[None, :],
                   np.array([self.heading % 360.0]), self.place, src)

    # ------------------------------------------------------------------ relative moves
    def _label(self, step: Step) -> str:
        return f"segment {len(self.segments)} ('{step.source}')"

    def _timed_move(self, step: Step, action: str, length: float, asked_mps: float | None) -> tuple[str, int]:
        """(content, frames) of a move of `length` metres: at a stated speed (the forward gait
        whose clips cover it, speeds.fit), over a stated duration, or at the gait's own pace."""
        if asked_mps is not None:
            chosen, note = self.speeds.fit(action, asked_mps)
            if note is not None:
                self.warnings.append(f"{self._label(step)}: {asked_mps:.2f} m/s asked; {note}.")
            return chosen, self._nframes(length / asked_mps)
        if step.duration_s is not None:
            needed = length / step.duration_s
            chosen, note = self.speeds.fit(action, needed) if length > 0 else (action, None)
            if note is not None:
                self.warnings.append(f"{self._label(step)}: {length:.1f} m in {step.duration_s:g} s needs "
                                     f"{needed:.1f} m/s; {note}.")
            return chosen, self._nframes(step.duration_s)
        return action, self._travel_frames(length, step, action)

    def relative(self, step: Step) -> None:
        """A straight move `direction_deg` from the facing (+ = left). Where the straight line
        leaves the scene or meets an obstacle, the move is routed around it to the same end point
        when that point is free (in the bounds, clear of obstacles) and a way leads there, else
        shortened to the free part of the line; either with a warning naming the move and what
        was in the way."""
        d = ((step.direction_deg + 180.0) % 360.0) - 180.0
        gait = step.action if step.action in ("walk", "run", "dash") else "walk"
        content = gait if abs(d) <= 60 else ("walk-back" if abs(d) >= 120 else
                                             ("walk-left" if d > 0 else "walk-right"))
        if step.distance_m is not None:
            length = step.distance_m
        elif step.as_previous and self.last_move_m is not None:
            length = self.last_move_m
        elif step.steps is not None:
            length = step.steps * self.speeds.step_m(content, step.style)
        else:
            speed = step.speed_mps or self._speed(content, step.style, step.speed_factor)
            length = speed * (step.duration_s if step.duration_s is not None else DEFAULT_MOVE_S)
        self.last_move_m = length  # as asked, before any cut for the scene
        heading = self.heading + d
        free = free_length(self.graph, self.pos, heading, length)
        if free < length - 0.05:
            what = blocker(self.scene, straight(self.pos, heading, min(free + 0.1, length))[1])
            end = straight(self.pos, heading, length)[1]
            route = self.graph.route(self.pos, end)
            if route is not None:
                self._routed(step, content, heading, route, length, what)
                return
            why = self._end_blocked(end, length)
            if free < 0.1:
                self.warnings.append(f"{self._label(step)}: no room to move ({what} is in the way; {why}); "
                                     "left out.")
                return
            self.warnings.append(f"{self._label(step)}: shortened from {length:.2f} m to {free:.2f} m: "
                                 f"{what} is in the way ({why}).")
        if free < length:  # free_length's resolution: a cut under it is kept clear but not worth a warning
            if step.duration_s is not None and step.speed_mps is None:
                step = replace(step, duration_s=step.duration_s * free / length)
            length = free
        content, nframes = self._timed_move(step, content, length, step.speed_mps)
        pts = straight(self.pos, heading, length)
        samples = resample(pts, nframes)
        # sidesteps and backward walks keep the facing; forward gaits face where they go
        face = heading if content in ("walk", "run", "dash") else self.heading
        facing = np.full(len(samples), face % 360.0)
        src: Source = "story" if (step.duration_s is not None or step.speed_mps is not None) else "path"
        self._emit(step, "locomotion", content, nframes, samples, facing, None, src,
                   length * self.fps / nframes)
        self.pos, self.node, self.place = samples[-1].copy(), None, None
        self.heading = face % 360.0

    def _end_blocked(self, end: np.ndarray, length: float) -> str:
        """Why a blocked move cannot be routed to its end point `end` (2,), in words."""
        g = self.graph
        if not inside_bounds(end[None, :], g.obstacles)[0]:
            return f"its end, {length:.2f} m away, is outside the scene"
        if not g.is_free(end[None, :]):
            return f"its end is inside or within {g.clearance_m:g} m of {blocker(self.scene, end)}"
        return "no way leads around it to its end"

    def _routed(self, step: Step, content: str, heading: float, route: np.ndarray, straight_m: float,
                what: str) -> None:
        """The relative move along `route` (M, 2), a way around `what` to the straight move's end:
        timed for the route's length (at the stated speed, over the stated duration, or at the
        gait's pace); forward gaits face along the route and turn back to the move's heading
        over its last ROUTE_EASE_S, so that the next relative move means what it says."""
        length = path_length(route)
        self.warnings.append(f"{self._label(step)}: routed around {what}: the straight {straight_m:.2f} m "
                             f"is blocked; the way around to its end is {length:.2f} m.")
        content, nframes = self._timed_move(step, content, length, step.speed_mps)
        samples = resample(route, nframes)
        forward = content in ("walk", "run", "dash")
        if forward:
            facing = _ease_to(_facings(samples, heading, 0.0), heading, self._nframes(ROUTE_EASE_S))
        else:  # a sidestep or a backward walk keeps the facing along its way
            facing = np.full(len(samples), self.heading % 360.0)
        src: Source = "story" if (step.duration_s is not None or step.speed_mps is not None) else "path"
        self._emit(step, "locomotion", content, nframes, samples, facing, None, src, length * self.fps / nframes)
        self.pos, self.node, self.place = samples[-1].copy(), None, None
        self.heading = (heading if forward else self.heading) % 360.0

    def turn(self, step: Step) -> None:
        """A turn by `turn_deg` on the spot (+ = left): the position held, the facing turning
        steadily from the heading to heading + turn_deg (a turning walk's clips, held in place
        by retrieval: the data has no turn without steps)."""
        deg = step.turn_deg
        content = "walk-turn-left" if deg > 0 else "walk-turn-right"
        seconds = step.duration_s if step.duration_s is not None else max(1.0, abs(deg) / 90.0)
        nframes = self._nframes(seconds)
        samples = np.repeat(self.pos[None, :], nframes + 1, axis=0)
        facing = np.mod(self.heading + deg * np.linspace(0.0, 1.0, nframes + 1), 360.0)
        self._emit(step, "locomotion", content, nframes, samples, facing, self.place,
                   "story" if step.duration_s is not None else "default", 0.0)
        self.heading = float(facing[-1])
        self.turned_here = True

    def stand(self, step: Step) -> None:
        """Standing still where the character is, facing as it does, for the step's duration."""
        if step.location is not None and step.location != self.place:  # "waits at the gate"
            walk = Step("locomotion", "walk", step.style, step.location, None, source=step.source, span=step.span)
            self.go(walk, SceneGraph.location_node(self.names.index(step.location)), step.location)
        seconds = step.duration_s if step.duration_s is not None else DEFAULT_STAND_S
        src: Source = "story" if step.duration_s is not None else "default"
        self._emit(step, "action", "stand", self._nframes(seconds), self.pos[None, :],
                   np.array([self.heading % 360.0]), self.place, src)

    def circle(self, step: Step) -> None:
        """A walk once around a circle on the left (turn_deg 360) or right (-360)."""
        pts = fitting_arc(self.graph, self.pos, self.heading, step.turn_deg, CIRCLE_RADIUS_M)
        if pts is None:
            self.warnings.append(f"{self._label(step)}: no room for a circle; left out.")
            return
        gait = step.action if step.action in ("walk", "run", "dash") else "walk"
        length = path_length(pts)
        content, nframes = self._timed_move(step, gait, length, step.speed_mps)
        samples = resample(pts, nframes)
        facing = _facings(samples, self.heading, 0.0)
        self._emit(step, "locomotion", content, nframes, samples, facing, None,
                   "story" if step.duration_s is not None else "path", length * self.fps / nframes)
        self.pos, self.node, self.place = samples[-1].copy(), None, None
        self.heading = float(facing[-1])

    def run(self, steps: list[Step]) -> list[Segment]:
        for step in steps:
            self.step(step)
        self._fill_samples()
        return self.segments

    def step(self, step: Step) -> None:
        """Lay out one step after the ones before (its path samples are filled in by run())."""
        if step.kind == "action":
            self.act(step)
        elif step.kind == "shift":
            self.shift(step)
        elif step.kind == "relative":
            self.relative(step)
        elif step.kind == "turn":
            self.turn(step)
        elif step.kind == "stand":
            self.stand(step)
        elif step.kind == "circle":
            self.circle(step)
        elif step.kind == "wander":
            if step.location is not None and step.location != self.place:
                self.go(Step("locomotion", step.action, step.style, step.location, None,
                             step.speed_factor, source=step.source),
                        SceneGraph.location_node(self.names.index(step.location)),
                        step.location)
            self.wander(step)
        elif step.to_start:
            self.go(step, 0, None)
        elif step.back:
            prev = self.history[-2] if len(self.history) >= 2 else 0
            if self.node is None:
                prev = self.history[-1]
            self.go(step, prev, self.names[prev - 1] if prev > 0 else None)
        else:
            assert step.location is not None
            self.go(step, SceneGraph.location_node(self.names.index(step.location)),
                    step.location)

    def _fill_samples(self) -> None:
        # rounded and made lists for the whole plan at once: per segment, the numpy calls
        # cost more than the conversion of its points (the same values either way)
        if not self._samples:
            return
        ends = np.cumsum([len(p) for p, _ in self._samples]).tolist()
        paths = np.round(np.concatenate([p for p, _ in self._samples]), 4).tolist()
        facings = np.round(np.concatenate([f for _, f in self._samples]), 2).tolist()
        start = 0
        for seg, end in zip(self.segments, ends, strict=True):
            seg.path, seg.facing = paths[start:end], facings[start:end]
            start = end
        self._samples = []


def _states_speed(step: Step) -> bool:
    """Whether the story says how fast the move goes: a speed, a pace word ("slowly"), or a
    distance in a stated time (a duration alone keeps the gait's pace)."""
    distance = step.distance_m is not None or step.steps is not None
    return step.speed_mps is not None or step.speed_factor != 1.0 or (step.duration_s is not None and distance)


def _layer(step: Step) -> SegmentLayer:
    """A gesture step as the upper-body layer of a locomotion segment."""
    return SegmentLayer.model_construct(
        action=step.action, text=step.text or segment_text(step.action, None), source=step.source or None,
        story_span=None if step.span is None else list(step.span))
