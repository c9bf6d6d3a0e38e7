"""Keeping the animation on its path: routes by arc length and bounded root corrections.

Game motion matching (orangeduck/Motion-Matching controller.cpp) keeps a character on the
wanted trajectory by pulling the animation root toward it every frame: an exponential
adjustment with a half-life (0.1 s position, 0.2 s rotation), limited to a fraction of the
clip's own velocity so the correction hides inside the motion, and a hard clamp to a maximum
distance. The same idea here, frame by frame over a pick:

- A `Route` is a locomotion segment's path by arc length (the planner's obstacle-free
  polyline) with the plan's facing per point; progress along it comes from where the
  character actually is, not from the clock, so a slow gait is late, never off its path.
- `follow` integrates the clip's own ground displacement, rotated by the pick's alignment
  plus a yaw adjustment that turns the clip toward the route's facing, adds a position
  adjustment toward the route, and clamps the hip to `max_distance_m` of it: the hip cannot
  leave the corridor the planner kept clear of obstacles.
- For an action the route is one point (its place) and the clamp radius the anchor radius.

The output is one ground transform per frame (rotation_deg, x, z) that proto.v1.ClipRef
carries as `frame_transforms`; the blender applies them, and the foot-locking pass removes
the foot sliding the corrections cause.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.character import angle_to_direction, direction_to_angle_deg, wrap_angle_deg


@dataclass(frozen=True)
class FollowParams:
    """Correction gains (FPS: the output frame rate)."""

    position_half_life_s: float = 0.1
    rotation_half_life_s: float = 0.2
    max_velocity_ratio: float = 0.5  # position adjustment <= this * the clip's own ground speed
    min_adjust_mps: float = 0.05  # ... plus this, so a standing clip can still be held in place
    max_distance_m: float = 0.15  # hard clamp of the hip to the route
    max_turn_dps: float = 120.0  # yaw adjustment rate limit, degrees/second
    max_turn_accel_dps2: float = 720.0  # ... and its change: a turn starts and stops smoothly
    min_progress_ratio: float = 0.3  # progress never slower than this * the wanted speed
    pace_ratio: float = 0.0  # pull along the route toward the wanted pace, <= this * the clip's speed
    pace_half_life_s: float = 0.5
    fps: float = CANONICAL_FPS


class Route:
    """A ground polyline by arc length, with a facing (degrees) per point.

    points: (N, 2) metres, N >= 1; facing: (N,) degrees. Zero-length steps are dropped."""

    def __init__(self, points: np.ndarray, facing: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        fac = np.asarray(facing, dtype=float).reshape(-1)
        if len(pts) == 0 or len(fac) != len(pts):
            raise ValueError(f"a route needs N >= 1 points and N facings, got {pts.shape} and {fac.shape}")
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
        pts, fac = pts[keep], fac[keep]
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(step)])
        self.points = pts
        self.facings = fac  # (N,) degrees, at the points
        self._x = pts[:, 0].tolist()
        self._z = pts[:, 1].tolist()
        self._cum = cum.tolist()
        self._dirs = angle_to_direction(fac)  # (N, 2) facings as vectors, interpolated
        self.length = float(cum[-1])
        self.end = pts[-1].copy()

    def _locate(self, s: float) -> tuple[int, float]:
        """(segment index i, weight w in [0, 1]) of arc length s, clamped to the route."""
        if len(self._cum) == 1:
            return 0, 0.0
        s = min(max(s, 0.0), self.length)
        i = min(bisect_right(self._cum, s) - 1, len(self._cum) - 2)
        span = self._cum[i + 1] - self._cum[i]
        return i, (s - self._cum[i]) / span if span > 0 else 0.0

    def point(self, s: float) -> tuple[float, float]:
        i, w = self._locate(s)
        if len(self._x) == 1:
            return self._x[0], self._z[0]
        return self._x[i] + w * (self._x[i + 1] - self._x[i]), self._z[i] + w * (self._z[i + 1] - self._z[i])

    def tangent(self, s: float) -> tuple[float, float]:
        """Unit direction of travel at s ((0, 1) for a one-point route)."""
        if len(self._x) == 1:
            return 0.0, 1.0
        i, _ = self._locate(s)
        dx, dz = self._x[i + 1] - self._x[i], self._z[i + 1] - self._z[i]
        n = math.hypot(dx, dz)
        return dx / n, dz / n

    def facing(self, s: float) -> float:
        """Wanted facing at s, degrees."""
        i, w = self._locate(s)
        d = self._dirs[i] if len(self._x) == 1 else (1 - w) * self._dirs[i] + w * self._dirs[i + 1]
        return float(direction_to_angle_deg(d))

    def project(self, x: float, z: float, s_lo: float, s_hi: float) -> float:
        """Arc length of the route point nearest to (x, z) among s in [s_lo, s_hi] (plain
        floats: called every frame on a handful of segments, where numpy's call overhead
        dominates)."""
        if len(self._x) == 1:
            return 0.0
        a, _ = self._locate(s_lo)
        b, _ = self._locate(s_hi)
        best_d2, best_s = math.inf, s_lo
        xs, zs, cum = self._x, self._z, self._cum
        for i in range(a, b + 1):
            sx, sz = xs[i + 1] - xs[i], zs[i + 1] - zs[i]
            length2 = sx * sx + sz * sz
            t = ((x - xs[i]) * sx + (z - zs[i]) * sz) / length2 if length2 > 0 else 0.0
            t = min(max(t, 0.0), 1.0)
            dx, dz = xs[i] + t * sx - x, zs[i] + t * sz - z
            d2 = dx * dx + dz * dz
            if d2 < best_d2:
                best_d2, best_s = d2, cum[i] + t * (cum[i + 1] - cum[i])
        return min(max(best_s, s_lo), s_hi)


@dataclass
class FollowState:
    """Where the corrected character is: ground position (x, z), facing (degrees), the
    rotation the playing clip is placed with (degrees), and progress along the route (m)."""

    x: float
    z: float
    facing: float
    rotation: float
    progress: float = 0.0
    turn_rate: float = 0.0  # the yaw adjustment's current rate, degrees/frame
    paced: float = 0.0  # where along the route the wanted pace would be (m)


@dataclass(frozen=True)
class FollowResult:
    transforms: np.ndarray  # (n, 3) per frame [rotation_deg, x, z] for apply_ground_transform
    states: list[FollowState]  # the corrected state at each frame and after the last one placed
    arrived_at: int | None  # frames to play when the hip arrived (its frame arrived_at - 1 is within the radius)


def follow(
    origin: np.ndarray,
    facing: np.ndarray,
    start: FollowState,
    route: Route,
    params: FollowParams,
    *,
    target_facing: float | None = None,
    clamp_m: float | None = None,
    arrival_radius_m: float | None = None,
    speed_mps: float = 0.0,
    facing_offset_deg: float = 0.0,
    stop_past_end: bool = False,
) -> FollowResult:
    """Place n frames of a clip along a route with bounded corrections.

    origin: (n + 1, 2) the clip's own ground root positions (clip space) for the pick's frames
    and the one after; facing: (n + 1,) their facings (degrees, clip space). `start` places
    frame 0 (its rotation maps clip space to the world). target_facing: hold this facing
    (actions) instead of the route's. clamp_m: the hard clamp radius (default
    params.max_distance_m). arrival_radius_m: stop at the first frame within this distance of
    the route's end once progress has nearly reached it (locomotion); only the first
    `arrived_at` transforms and arrived_at + 1 states are then meaningful. speed_mps: the
    wanted speed along the route; progress (monotonic) advances at least
    params.min_progress_ratio times it, so a character that cannot make headway (a clip that
    turns the wrong way at a hairpin) is led on by the clamp instead of stalling.
    facing_offset_deg: added to the route's facing (a clip that travels at another angle to its
    facing than the plan's, services.retrieval.domain.travel_offset). stop_past_end: also stop
    at the first frame whose progress is at the route's end, whose hip has passed it (along the
    route's last direction) and comes no nearer to it: a clip faster than planned, or one the
    clamp keeps off the end point, would otherwise run on the spot against the clamp there."""
    origin = np.asarray(origin, dtype=float)
    facing = np.asarray(facing, dtype=float)
    n = len(origin) - 1
    if n < 1 or facing.shape != (n + 1,):
        raise ValueError(f"follow needs (n + 1, 2) origins and (n + 1,) facings, got {origin.shape}, {facing.shape}")
    dt = 1.0 / params.fps
    k_pos = 1.0 - 0.5 ** (dt / params.position_half_life_s)
    k_rot = 1.0 - 0.5 ** (dt / params.rotation_half_life_s)
    max_turn = params.max_turn_dps * dt
    max_turn_change = params.max_turn_accel_dps2 * dt * dt
    clamp = params.max_distance_m if clamp_m is None else clamp_m
    ex, ez = float(route.end[0]), float(route.end[1])
    etx, etz = route.tangent(route.length)
    last_gap = math.inf
    ox, oz = origin[:, 0].tolist(), origin[:, 1].tolist()
    fc = facing.tolist()

    x, z, rot, s, rate, paced = start.x, start.z, start.rotation, start.progress, start.turn_rate, start.paced
    k_pace = 1.0 - 0.5 ** (dt / params.pace_half_life_s)
    transforms = np.empty((n, 3))
    states = [FollowState(x, z, wrap_angle_deg(fc[0] + rot), rot, s, rate, paced)]
    arrived_at = None
    for j in range(n):
        c, si = math.cos(math.radians(rot)), math.sin(math.radians(rot))
        transforms[j] = (rot, x - (c * ox[j] + si * oz[j]), z - (-si * ox[j] + c * oz[j]))
        # frame j is the segment's last when it is within the arrival radius of the end
        here_arrived = (
            arrival_radius_m is not None
            and s >= route.length - 2 * arrival_radius_m
            and math.hypot(x - ex, z - ez) <= arrival_radius_m
        )
        # past the end and no nearer than a frame before: running on against the clamp
        gap = math.hypot(x - ex, z - ez)
        here_arrived = here_arrived or (
            stop_past_end and route.length > 0 and s >= route.length
            and (x - ex) * etx + (z - ez) * etz >= 0 and gap >= last_gap - 1e-6
        )
        last_gap = gap
        # the clip's own step, in the world
        dx0, dz0 = ox[j + 1] - ox[j], oz[j + 1] - oz[j]
        dx, dz = c * dx0 + si * dz0, -si * dx0 + c * dz0
        step = math.hypot(dx, dz)
        # turn toward the wanted facing (exponential, rate- and acceleration-limited: a yaw
        # rate that jumps turns every joint at once, a jerk spike); the step turns with it
        want = route.facing(s) + facing_offset_deg if target_facing is None else target_facing
        wanted_rate = max(-max_turn, min(max_turn, wrap_angle_deg(want - wrap_angle_deg(fc[j] + rot)) * k_rot))
        rate += max(-max_turn_change, min(max_turn_change, wanted_rate - rate))
        turn = rate
        rot = wrap_angle_deg(rot + turn)
        c2, s2 = math.cos(math.radians(turn)), math.sin(math.radians(turn))
        dx, dz = c2 * dx + s2 * dz, -s2 * dx + c2 * dz
        x, z = x + dx, z + dz
        # progress: the nearest route point just ahead (never back: at a hairpin the other leg
        # is as near), and at least the minimum rate
        if route.length > 0:
            floor = min(s + params.min_progress_ratio * speed_mps * dt, route.length)
            s = max(route.project(x, z, s, s + max(0.05, 3.0 * step)), floor)
        # pull toward the route (bounded by the clip's own speed), then clamp to it; with a
        # pace, also along it toward where the wanted speed would be (a clip a little faster
        # or slower than planned keeps the plan's pace within pace_ratio of its own speed)
        px, pz = route.point(s)
        ax, az = (px - x) * k_pos, (pz - z) * k_pos
        if params.pace_ratio > 0 and route.length > 0:
            paced = min(paced + speed_mps * dt, route.length)
            tx, tz = route.tangent(s)
            along = max(-params.pace_ratio * step, min(params.pace_ratio * step, (paced - s) * k_pace))
            ax, az = ax + along * tx, az + along * tz
        limit = (params.max_velocity_ratio + params.pace_ratio) * step + params.min_adjust_mps * dt
        amag = math.hypot(ax, az)
        if amag > limit:
            ax, az = ax * limit / amag, az * limit / amag
        x, z = x + ax, z + az
        ddx, ddz = x - px, z - pz
        dist = math.hypot(ddx, ddz)
        if dist > clamp:
            x, z = px + ddx * clamp / dist, pz + ddz * clamp / dist
        states.append(FollowState(x, z, wrap_angle_deg(fc[j + 1] + rot), rot, s, rate, paced))
        if here_arrived:
            arrived_at = j + 1
            break
    return FollowResult(transforms, states, arrived_at)


__all__ = ["FollowParams", "FollowResult", "FollowState", "Route", "follow"]
