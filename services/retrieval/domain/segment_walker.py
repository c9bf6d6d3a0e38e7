"""Playing a plan segment by segment: locomotion until the character arrives, actions for
their stated frames, every frame placed by the path follower.

The plan's times are estimates. A locomotion segment ends when the hip is within
`arrival.radius_m` of its end point (or, with a warning, after `arrival.max_time_factor` times
its planned duration); the next segment starts on that frame. A locomotion segment with a
stated duration and no destination ("walks around for five seconds") and an action play
exactly their planned number of frames, the first along its route, the second anchored at
its place. Each pick is searched as in the paper
(text candidates, then motion matching), with the trajectory query taken from the route
ahead at the segment's speed, so the query asks for what the character can do from where it
is, not for where the clock says it should be.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from motioncore import CANONICAL_FPS, budget
from motioncore.character import direction_to_angle_deg, ground_transform_between, rotate_ground, wrap_angle_deg
from proto.v1.common import ClipRef
from proto.v1.retrieval import Pick
from services.retrieval.domain.busy_clips import BusyClips
from services.retrieval.domain.features import TRAJECTORY_COLUMNS, TRAJECTORY_OFFSETS, trajectory_features
from services.retrieval.domain.layer_pick import choose_layer_clip
from services.retrieval.domain.path_follower import FollowParams, FollowState, Route, follow
from services.retrieval.domain.plan_track import PlanTrack, SegmentFrames
from services.retrieval.domain.standing import STANDING_ACTIONS, TURN_ACTIONS, eased_yaw, standing_pose


@dataclass(frozen=True)
class SegmentRoute:
    """What the walker needs of one plan segment beyond its frames."""

    route: Route  # locomotion: the path by arc length; action: its place (one point)
    speed_mps: float  # locomotion: the wanted ground speed; 0 for actions
    facing: float  # action: the facing to hold, degrees; locomotion: the facing at the end
    location: str | None
    timed: bool = False  # locomotion that ends on the clock: a stated duration and no destination


def segment_routes(plan, track: PlanTrack, first: int = 0) -> list[SegmentRoute]:  # noqa: ANN001 - proto.v1.plan.Plan
    """Routes of a validated plan (plan_track checked paths, facings and times), of its
    segments from `first` on (a walk resumed there needs no others)."""
    out = []
    for seg, frames in zip(plan.segments[first:], track.segments[first:], strict=True):
        budget.check("reading the plan")
        path = np.asarray(seg.path, dtype=float).reshape(-1, 2)
        facing = np.asarray(seg.facing, dtype=float) if len(seg.facing or []) == len(path) else None
        if facing is None:
            facing = np.array(
                [track.facing_at(frames.first + min(i, frames.stop - frames.first)) for i in range(len(path))]
            )
        duration = (frames.stop - frames.first) / CANONICAL_FPS
        if seg.kind == "locomotion" and len(path) > 1:
            route = Route(path, facing)
            speed = getattr(seg, "speed_mps", None) or route.length / max(duration, 1.0 / CANONICAL_FPS)
            location = getattr(seg, "location", None)
            timed = location is None and getattr(seg, "duration_source", None) == "story"
            out.append(SegmentRoute(route, float(speed), float(facing[-1]), location, timed))
        else:
            out.append(SegmentRoute(Route(path[:1], facing[:1]), 0.0, float(facing[0]), getattr(seg, "location", None)))
    return out


@dataclass
class WalkState:
    """The character between picks: the corrected ground state, the database frame that
    plays next (None: unconstrained, the first pick) and the output frame."""

    follow: FollowState
    next_frame: int | None
    frame: int = 0


@dataclass(frozen=True)
class WalkCheckpoint:
    """The walk as it stands when segment `segment` starts: everything its picks and every later
    pick depend on besides the plan (the state and the seeded generator's position). Resuming
    from it gives the picks the walk would have made from there, bit for bit."""

    segment: int
    state: WalkState
    rng_state: dict

    @staticmethod
    def take(segment: int, state: WalkState, rng: np.random.Generator) -> WalkCheckpoint:
        return WalkCheckpoint(segment, copy.deepcopy(state), dict(rng.bit_generator.state))

    def resume(self) -> tuple[WalkState, np.random.Generator]:
        """A fresh copy of the state and a generator at the recorded position."""
        rng = np.random.default_rng()
        rng.bit_generator.state = self.rng_state
        return copy.deepcopy(self.state), rng


class SegmentWalker:
    """Turns a plan into picks with a MotionMatcher's search (matcher.py)."""

    def __init__(self, matcher, busy: BusyClips | None = None) -> None:  # noqa: ANN001 - MotionMatcher
        self.m = matcher
        self.busy = busy or BusyClips()  # clips other characters play, and when
        cfg = matcher.config
        self.cfg = cfg.matching
        self.arrival = cfg.arrival
        self.follow_params = FollowParams(**cfg.follow.model_dump())  # same fields, fps 30

    # ------------------------------------------------------------------ queries
    def _targets(self, state: WalkState, seg: SegmentRoute, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """Future ground positions (3, 2) and facings (3,) at TRAJECTORY_OFFSETS frames."""
        fs = state.follow
        if kind == "locomotion":
            ahead = [fs.progress + seg.speed_mps * k / CANONICAL_FPS for k in TRAJECTORY_OFFSETS]
            pos = np.array([seg.route.point(s) for s in ahead])
            fac = np.array([seg.route.facing(s) for s in ahead])
            return pos, fac
        place = np.asarray(seg.route.point(0.0))
        return np.repeat(place[None], len(TRAJECTORY_OFFSETS), axis=0), np.full(len(TRAJECTORY_OFFSETS), seg.facing)

    def query(self, state: WalkState, seg: SegmentRoute, kind: str) -> np.ndarray:
        m = self.m
        if state.next_frame is not None:
            q = m.normalised[state.next_frame].copy()
        else:
            q = np.zeros(m.normalised.shape[1], dtype=np.float32)
        pos, fac = self._targets(state, seg, kind)
        here = np.array([[state.follow.x, state.follow.z]])
        traj = trajectory_features(here, np.array([state.follow.facing]), pos[None], fac[None])[0]
        cols = TRAJECTORY_COLUMNS
        q[cols] = (traj - m.store.mean[cols]) / m.store.scale[cols]
        return q

    def steer(
        self, chosen: int, clip_stop: int, rotation: float, state: WalkState, seg: SegmentRoute, max_deg: float
    ) -> float:
        """Turn a newly entered locomotion clip so its next `steer_lookahead` frames head for
        the route point the character should reach by then (by at most max_deg)."""
        if max_deg <= 0:
            return rotation
        origin = self.m.store.origin
        ahead = min(chosen + self.cfg.steer_lookahead, clip_stop - 1)
        moves = rotate_ground(origin[ahead] - origin[chosen], rotation)
        fs = state.follow
        target = seg.route.point(fs.progress + seg.speed_mps * (ahead - chosen) / CANONICAL_FPS)
        wanted = np.asarray(target) - np.array([fs.x, fs.z])
        if np.linalg.norm(moves) < 0.2 or np.linalg.norm(wanted) < 0.2:
            return rotation
        delta = float(wrap_angle_deg(direction_to_angle_deg(wanted) - direction_to_angle_deg(moves)))
        return float(wrap_angle_deg(rotation + float(np.clip(delta, -max_deg, max_deg))))

    def _anchor(self, seg: SegmentRoute, state: WalkState) -> tuple[SegmentRoute, float | None]:
        """Where a standing segment is held: its place, or, if the character did not get
        there (a missed arrival was already reported), where it stands, so the anchor's clamp
        never pulls it across the room in one frame. Returns (route, gap or None)."""
        place = np.asarray(seg.route.point(0.0))
        here = np.array([state.follow.x, state.follow.z])
        gap = float(np.linalg.norm(here - place))
        if gap <= self.arrival.anchor_radius_m:
            return seg, None
        held = Route(here[None], np.array([seg.facing]))
        return SegmentRoute(held, seg.speed_mps, seg.facing, seg.location), gap

    def _fast_enough(
        self, costs: np.ndarray, found: np.ndarray, speed_mps: float, *, strict: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """The search results (K,) whose clip moves at least `min_speed_ratio` of the wanted
        speed over the next second, if any does. With a light trajectory weight the pose
        decides, and in a small database the best pose can be a take's standing start: the
        follower would then drag it along (a late, sliding walk). strict: none if none is."""
        ratio = self.cfg.min_speed_ratio
        if ratio <= 0 or speed_mps <= 0 or not len(found):
            return costs, found
        origin, fps = self.m.store.origin, self.m.db.fps
        ahead = np.minimum(found + int(fps), self.m.clip_stop[self.m.db.frame_clip[found]] - 1)  # a second on
        moved = np.linalg.norm(origin[ahead] - origin[found], axis=1) / np.maximum((ahead - found) / fps, 1e-6)
        fast = moved >= ratio * speed_mps
        return (costs[fast], found[fast]) if fast.any() or strict else (costs, found)

    def _not_busy(
        self, costs: np.ndarray, found: np.ndarray, start: int, stop: int
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """The search results (K,) whose clip no other character plays in output frames
        [start, stop); all of them (and True) when every one is busy."""
        if not self.busy or not len(found):
            return costs, found, False
        free = self.busy.free_mask(self.m.db.frame_clip[found], start, stop)
        return (costs[free], found[free], False) if free.any() else (costs, found, True)

    def _hold(self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState) -> Pick:
        """A standing segment (or a turn on the spot): the database's standing pose
        (standing.py) held where the character stands, turned from its facing to the
        segment's over the segment; the blender fills the seams as at any other pick."""
        m = self.m
        pose = standing_pose(m.db)
        n = frames.stop - frames.first
        fs = state.follow
        facings = eased_yaw(fs.facing, seg.facing, n) if frames.action in TURN_ACTIONS else np.full(n, fs.facing)
        here = np.array([fs.x, fs.z])
        origin, facing0 = m.store.origin[pose.frame], float(m.store.facing[pose.frame])
        rows = []
        for f in facings:
            rotation, translation = ground_transform_between(origin, facing0, here, float(f))
            rows.append((rotation, float(translation[0]), float(translation[1])))
        turned = float(wrap_angle_deg(facings[-1] - fs.facing))
        what = f"turned {turned:+.0f} deg on the spot" if frames.action in TURN_ACTIONS else "held"
        info = m.db.clips[pose.clip_id]
        pick = Pick(
            segment_index=frames.index,
            clip=ClipRef(
                db_version=m.db.version,
                clip_id=pose.clip_id,
                start=pose.local,
                stop=pose.local + 1,
                rotation_deg=rows[0][0],
                translation_m=(rows[0][1], rows[0][2]),
                frame_transforms=rows,
                hold_frames=n,
            ),
            output_start_frame=state.frame,
            caption=info.captions[0] if info.captions else info.content,
            similarity=0.0,  # not a text match: the pose of a take's standing start
            feature_cost=0.0,
            hold=f"standing pose: frame {pose.local} of clip {pose.clip_id} ({info.name}), the stillest "
            f"standing start of the database ({pose.speed_mps:.3f} m/s), {what} for {n} frames",
        )
        state.follow = FollowState(fs.x, fs.z, float(wrap_angle_deg(facings[-1])), rows[-1][0], 0.0, 0.0, 0.0)
        state.next_frame = pose.frame + 1 if pose.frame + 1 < int(m.clip_stop[pose.clip_id]) else None
        state.frame += n
        return pick

    # ------------------------------------------------------------------ the walk
    def picks(
        self, track: PlanTrack, routes: list[SegmentRoute], state: WalkState, rng: np.random.Generator,
        first: int = 0, record: dict[int, WalkCheckpoint] | None = None,
    ) -> Generator[Pick, None, None]:
        """Picks from segment `first` on (state and rng as they stand there; routes of the
        segments from `first` on); `record` gets a WalkCheckpoint at the start of every segment walked."""
        for k, (frames, seg) in enumerate(zip(track.segments[first:], routes, strict=True), start=first):
            if record is not None:
                record[k] = WalkCheckpoint.take(k, state, rng)
            yield from self._segment(frames, seg, state, rng)

    def _segment(
        self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState, rng: np.random.Generator
    ) -> Generator[Pick, None, None]:
        m, cfg = self.m, self.cfg
        planned = frames.stop - frames.first
        # three ways a segment ends: arriving at its place (locomotion to somewhere), on the
        # clock along its route (a stated duration with no destination: "walks around for 5 s"),
        # on the clock at its place (actions)
        on_route = frames.kind == "locomotion" and seg.route.length > self.arrival.radius_m
        moving = on_route and not seg.timed
        late = planned * self.arrival.max_time_factor + self.arrival.extra_s * m.db.fps
        cap = int(math.ceil(late)) if moving else planned
        cands = m.candidates(frames.text, frames.kind)
        # standing with no standing caption to match (the text stage substituted one), or a turn
        # on the spot (a turning walk held in place under-turns): the standing pose, held / turned
        if not on_route and (frames.action in TURN_ACTIONS or (frames.action in STANDING_ACTIONS and cands.warnings)):
            yield self._hold(frames, seg, state)
            return
        warnings = list(cands.warnings)
        layer = None
        if frames.layer_text is not None:  # "waves while walking": one action clip over the segment's picks
            chosen_layer = choose_layer_clip(m, frames.layer_text, frames.index)
            layer, warnings = chosen_layer.clip, warnings + chosen_layer.warnings
        state.follow.progress = 0.0
        state.follow.paced = 0.0
        if not on_route:
            seg, gap = self._anchor(seg, state)
            if gap is not None:
                warnings.append(
                    f"segment {frames.index} ({frames.text!r}) starts {gap:.2f} m from "
                    f"{seg.location or 'its place'}: it is held where it starts"
                )
        played = 0
        first_pick = True
        while played < cap:
            remaining = cap - played
            q = self.query(state, seg, frames.kind)
            playing = None if state.next_frame is None else int(m.db.frame_clip[state.next_frame])
            costs, found, searched = m.pick_set(
                q, frames.kind, cands, pose=state.next_frame is not None, playing=playing
            )
            if moving:
                costs, found = self._fast_enough(costs, found, seg.speed_mps)
            window = (state.frame, state.frame + (cfg.step_frames if frames.kind == "locomotion" else remaining))
            costs, found, shared = self._not_busy(costs, found, *window)
            cost, chosen = m.choose(costs, found, rng)
            playing_on_ok = state.next_frame is not None and (
                not moving
                or len(self._fast_enough(costs[:1], np.array([state.next_frame]), seg.speed_mps, strict=True)[1]) > 0
            ) and not self.busy.busy(int(m.db.frame_clip[state.next_frame]), *window)
            if frames.kind == "locomotion" and playing_on_ok and len(costs):
                cost, chosen = m.prefer_continuation(q, state.next_frame, searched, float(costs[0]), cost, chosen)
            clip_id = int(m.db.frame_clip[chosen])
            clip_stop = int(m.clip_stop[clip_id])
            if frames.kind == "locomotion":
                n = min(cfg.step_frames, remaining, clip_stop - 1 - chosen)
            else:
                n = min(remaining, clip_stop - 1 - chosen)
                shortest = cfg.min_action_frames
                if 0 < remaining - n < shortest <= remaining - shortest:
                    n = remaining - shortest  # leave the next action pick a usable length
            fs = state.follow
            if chosen != state.next_frame:  # a new clip: place its frame on the character
                rotation, _ = ground_transform_between(
                    m.store.origin[chosen], float(m.store.facing[chosen]), np.array([fs.x, fs.z]), fs.facing
                )
                if frames.kind == "locomotion":
                    most = cfg.steer_first_deg if first_pick else cfg.steer_max_deg
                    rotation = self.steer(chosen, clip_stop, rotation, state, seg, most)
                fs = FollowState(
                    fs.x,
                    fs.z,
                    float(wrap_angle_deg(m.store.facing[chosen] + rotation)),
                    rotation,
                    fs.progress,
                    fs.turn_rate,
                    fs.paced,
                )
            placed = follow(
                m.store.origin[chosen : chosen + n + 1],
                m.store.facing[chosen : chosen + n + 1],
                fs,
                seg.route,
                self.follow_params,
                target_facing=None if on_route else seg.facing,
                clamp_m=None if on_route else self.arrival.anchor_radius_m,
                arrival_radius_m=self.arrival.radius_m if moving else None,
                speed_mps=seg.speed_mps if on_route else 0.0,
            )
            if placed.arrived_at is not None:
                n = placed.arrived_at
            pick_warnings = warnings
            warnings = []
            if shared:
                pick_warnings = [
                    *pick_warnings,
                    f"segment {frames.index} ({frames.text!r}): another character plays clip {clip_id} at the same "
                    "time; no other candidate clip fits here",
                ]
            if cost > self.arrival.far_cost:
                pick_warnings = [
                    *pick_warnings,
                    f"segment {frames.index} ({frames.text!r}): the nearest clip costs {cost:.0f} against the "
                    f"query (typically below {self.arrival.far_cost:.0f}); the path follower corrects the rest",
                ]
            played += n
            arrived = placed.arrived_at is not None
            if moving and not arrived and played >= cap:
                fs_end = placed.states[n]
                gap = math.hypot(fs_end.x - seg.route.end[0], fs_end.z - seg.route.end[1])
                pick_warnings = [
                    *pick_warnings,
                    f"segment {frames.index} ({frames.text!r}) did not reach "
                    f"{seg.location or 'its end'} within {cap / CANONICAL_FPS:.1f} s: {gap:.2f} m short",
                ]
            local = chosen - int(m.clip_start[clip_id])
            transforms = placed.transforms[:n]
            yield Pick(
                segment_index=frames.index,
                clip=ClipRef(
                    db_version=m.db.version,
                    clip_id=clip_id,
                    start=local,
                    stop=local + n,
                    rotation_deg=float(transforms[0, 0]),
                    translation_m=(float(transforms[0, 1]), float(transforms[0, 2])),
                    frame_transforms=[(float(r), float(x), float(z)) for r, x, z in transforms],
                ),
                output_start_frame=state.frame,
                caption=cands.lookup(clip_id)[1],
                similarity=cands.lookup(clip_id)[0],
                feature_cost=max(cost, 0.0),
                warnings=pick_warnings,
                layer=None if layer is None else layer.model_copy(update={"offset": played - n}),
            )
            state.follow = placed.states[n]
            state.next_frame = int(chosen + n)
            state.frame += n
            first_pick = False
            if arrived:
                break


__all__ = ["SegmentRoute", "SegmentWalker", "WalkCheckpoint", "WalkState", "segment_routes"]
