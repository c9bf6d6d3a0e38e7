"""Playing a plan segment by segment: locomotion until the character arrives, actions for
their stated frames, every frame placed by the path follower.

The plan's times are estimates. A locomotion segment ends when the hip is within
`arrival.radius_m` of its end point (or, with a warning, after `arrival.max_time_factor` times
its planned duration); the next segment starts on that frame. A locomotion segment with a
stated duration and no destination ("walks around for five seconds") and an action play
exactly their planned number of frames, the first along its route, the second anchored at
its place. In a plan whose fills are on the clock (`Plan.fills_on_clock`, a cast member's) a
standing fill plays until its planned end frame instead (at least FILL_MIN_FRAMES): the time a
walk before it ran late or early comes out of it, so a tie after it starts on the shared clock.
Each pick is searched as in the paper
(text candidates, then motion matching), with the trajectory query taken from the route
ahead at the segment's speed, so the query asks for what the character can do from where it
is, not for where the clock says it should be.

The walker is given what it reads and nothing more: a `MotionSearch` (the searches it asks
for; matcher.MotionMatcher is one) and `WalkArrays` (the database's per-frame and per-clip
facts, read-only views). Each step of a segment is one search, one length, one placement and
one pick (`SegmentWalker._segment`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Generator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from motioncore import CANONICAL_FPS, budget
from motioncore.character import direction_to_angle_deg, ground_transform_between, rotate_ground, wrap_angle_deg
from proto.v1.common import ClipRef, LayerClip
from proto.v1.plan import Plan
from proto.v1.retrieval import Pick
from services.retrieval.domain.busy_clips import BusyClips, BusyClipsBySegment
from services.retrieval.domain.candidates import Candidates
from services.retrieval.domain.config import RetrievalConfig
from services.retrieval.domain.features import TRAJECTORY_COLUMNS, TRAJECTORY_OFFSETS, trajectory_features
from services.retrieval.domain.layer_pick import LayerChoice
from services.retrieval.domain.path_follower import FollowParams, FollowResult, FollowState, Route, follow
from services.retrieval.domain.plan_track import PlanTrack, SegmentFrames
from services.retrieval.domain.retiming import (
    RateLimits,
    clip_speed,
    retimed_ground,
    step_frames_at,
    step_rate,
    whole_frames_rate,
)
from services.retrieval.domain.standing import STANDING_ACTIONS, TURN_ACTIONS, StandingPose, eased_yaw
from services.retrieval.domain.travel_offset import clip_travel_angle_deg, planned_travel_angle_deg, travel_offset_deg

if TYPE_CHECKING:
    from motiondb.database import ClipInfo, MotionDatabase
    from services.retrieval.domain.artifacts import FeatureStore

FILL_MIN_FRAMES = 6  # a fill on the clock after a late arrival still plays this many frames (a pose to blend through)


class MotionSearch(Protocol):
    """The searches a walk asks for (matcher.py says how each is made)."""

    def candidates(self, text: str, kind: str) -> Candidates:
        """The text stage: the clips a segment of this text and kind is searched among."""
        ...

    def pick_set(
        self, q: np.ndarray, kind: str, cands: Candidates, *, pose: bool = True, playing: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(costs, frames, clip ids searched) of the feature search for query q, best first."""
        ...

    def choose(self, costs: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> tuple[float, int]:
        """(cost, frame): the seeded choice among the nearly best results."""
        ...

    def prefer_continuation(
        self, q: np.ndarray, next_frame: int, clip_ids: np.ndarray, best: float, cost: float, chosen: int
    ) -> tuple[float, int]:
        """(cost, frame): the clip playing on instead of `chosen` when it costs about as little."""
        ...

    def layer_clip(self, text: str, segment_index: int) -> LayerChoice:
        """The upper-body layer's clip for a layered segment (layer_pick.py)."""
        ...

    def standing_pose(self) -> StandingPose:
        """The database's standing pose (standing.py)."""
        ...


def _read_only(array: np.ndarray) -> np.ndarray:
    """A view of `array` that cannot be written through (the array itself is left as it is)."""
    view = array.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True)
class WalkArrays:
    """The database's facts a walk reads: per frame (N) and per clip (C), read-only views of
    the matcher's and the database's arrays (nothing is copied)."""

    normalised: np.ndarray  # (N, D) z-scored matching features: a query's pose part
    feature_mean: np.ndarray  # (D,) the z-scoring of raw features: a query's trajectory part
    feature_scale: np.ndarray  # (D,)
    origin: np.ndarray  # (N, 2) each frame's character on the ground, metres
    facing: np.ndarray  # (N,) its facing, degrees
    frame_clip: np.ndarray  # (N,) the clip each frame belongs to
    clip_start: np.ndarray  # (C,) each clip's first frame
    clip_stop: np.ndarray  # (C,) one past its last frame
    clips: tuple[ClipInfo, ...]  # each clip's name and captions (a held pose's pick names its take)
    fps: float  # the database's frame rate
    db_version: str

    @staticmethod
    def of(
        db: MotionDatabase, store: FeatureStore, normalised: np.ndarray, clip_start: np.ndarray, clip_stop: np.ndarray
    ) -> WalkArrays:
        return WalkArrays(
            normalised=_read_only(normalised),
            feature_mean=_read_only(store.mean),
            feature_scale=_read_only(store.scale),
            origin=_read_only(store.origin),
            facing=_read_only(store.facing),
            frame_clip=_read_only(db.frame_clip),
            clip_start=_read_only(clip_start),
            clip_stop=_read_only(clip_stop),
            clips=tuple(db.clips),
            fps=float(db.fps),
            db_version=db.version,
        )


@dataclass(frozen=True)
class SegmentRoute:
    """What the walker needs of one plan segment beyond its frames."""

    route: Route  # locomotion: the path by arc length; action: its place (one point)
    speed_mps: float  # locomotion: the wanted ground speed; 0 for actions
    facing: float  # action: the facing to hold, degrees; locomotion: the facing at the end
    location: str | None
    timed: bool = False  # locomotion that ends on the clock: a stated duration and no destination
    stated_speed: bool = False  # locomotion whose story states its speed: its clips may be retimed to it

    @property
    def retimed(self) -> bool:
        """Its clips may play at a rate: a stated speed, or a route the plan fixed to end on a
        stated clock (a start from standing is made up on the way)."""
        return self.stated_speed or self.timed


def segment_routes(plan: Plan, track: PlanTrack, first: int = 0) -> list[SegmentRoute]:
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
            stated = getattr(seg, "speed_source", None) == "story"
            out.append(SegmentRoute(route, float(speed), float(facing[-1]), location, timed, stated))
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


@dataclass(frozen=True)
class SegmentEnd:
    """How a segment ends: on arriving at its place (locomotion to somewhere), on the clock
    along its route (a stated duration with no destination: "walks around for 5 s"), or on the
    clock at its place (actions)."""

    on_route: bool  # played along its route; else held at its place
    moving: bool  # ends on arrival; else on the clock
    cap: int  # the most frames it plays: the late limit of an arrival, or its planned frames


@dataclass(frozen=True)
class StepChoice:
    """One step's search result: the database frame it plays from, that frame's cost against
    the query, and whether every candidate clip was busy (another character plays it then)."""

    cost: float
    frame: int
    shared: bool


class SegmentWalker:
    """Turns a plan into picks with a MotionSearch over WalkArrays."""

    def __init__(
        self, search: MotionSearch, arrays: WalkArrays, config: RetrievalConfig,
        busy: BusyClipsBySegment | None = None, fills_on_clock: bool = False,
    ) -> None:
        self.search = search
        self.fills_on_clock = fills_on_clock  # standing fills end at their planned end frame (Plan.fills_on_clock)
        self.arrays = arrays
        self.busy_by_segment = busy or BusyClipsBySegment()  # clips other characters play, and when
        self.busy = BusyClips()  # the ones the segment being walked avoids
        self.cfg = config.matching
        self.arrival = config.arrival
        self.follow_params = FollowParams(**config.follow.model_dump())  # same fields, fps 30
        self.rate_limits = RateLimits(self.cfg.rate_min, self.cfg.rate_max, self.cfg.rate_tolerance)

    # ------------------------------------------------------------------ queries
    def _targets(self, state: WalkState, seg: SegmentRoute, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """Future ground positions (3, 2) and facings (3,) at TRAJECTORY_OFFSETS frames."""
        fs = state.follow
        if kind == "locomotion":
            speed = self._query_speed(state, seg)
            ahead = [fs.progress + speed * k / CANONICAL_FPS for k in TRAJECTORY_OFFSETS]
            pos = np.array([seg.route.point(s) for s in ahead])
            fac = np.array([seg.route.facing(s) for s in ahead])
            if seg.timed:  # on at its pace to the clock's end: no slowing into the end point
                past = np.maximum(np.array(ahead) - seg.route.length, 0.0)
                pos = pos + past[:, None] * np.asarray(seg.route.tangent(seg.route.length))[None, :]
            return pos, fac
        place = np.asarray(seg.route.point(0.0))
        return np.repeat(place[None], len(TRAJECTORY_OFFSETS), axis=0), np.full(len(TRAJECTORY_OFFSETS), seg.facing)

    def _query_speed(self, state: WalkState, seg: SegmentRoute) -> float:
        """The speed a locomotion query asks the clips to move at: the segment's, or where its
        clips may be retimed (SegmentRoute.retimed), the playing clip's own speed within what a
        rate in the limits turns into the segment's, so that a clip a rate can bring to the
        speed plays on instead of being swapped for a slow take's first steps."""
        own = None if not seg.retimed or state.next_frame is None else self._clip_speed(state.next_frame)
        if own is None:
            return seg.speed_mps
        return min(max(own, seg.speed_mps / self.cfg.rate_max), seg.speed_mps / self.cfg.rate_min)

    def _clip_end(self, frame: int) -> int:
        """One past the last database frame of the clip that `frame` is in."""
        return int(self.arrays.clip_stop[self.arrays.frame_clip[frame]])

    def _clip_speed(self, frame: int, frames: int | None = None) -> float | None:
        """The clip's own ground speed (m/s) over the `frames` from `frame` (default a second;
        None at its last frame)."""
        a = self.arrays
        stop = self._clip_end(frame)
        return clip_speed(a.origin, frame, stop, int(a.fps) if frames is None else frames, a.fps)

    def query(self, state: WalkState, seg: SegmentRoute, kind: str) -> np.ndarray:
        a = self.arrays
        if state.next_frame is not None:
            q = a.normalised[state.next_frame].copy()
        else:
            q = np.zeros(a.normalised.shape[1], dtype=np.float32)
        pos, fac = self._targets(state, seg, kind)
        here = np.array([[state.follow.x, state.follow.z]])
        traj = trajectory_features(here, np.array([state.follow.facing]), pos[None], fac[None])[0]
        cols = TRAJECTORY_COLUMNS
        q[cols] = (traj - a.feature_mean[cols]) / a.feature_scale[cols]
        return q

    def steer(
        self, chosen: int, clip_stop: int, rotation: float, state: WalkState, seg: SegmentRoute, max_deg: float
    ) -> float:
        """Turn a newly entered locomotion clip so its next `steer_lookahead` frames head for
        the route point the character should reach by then (by at most max_deg)."""
        if max_deg <= 0:
            return rotation
        origin = self.arrays.origin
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
        a = self.arrays
        origin, fps = a.origin, a.fps
        ahead = np.minimum(found + int(fps), a.clip_stop[a.frame_clip[found]] - 1)  # a second on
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
        free = self.busy.free_mask(self.arrays.frame_clip[found], start, stop)
        return (costs[free], found[free], False) if free.any() else (costs, found, True)

    def _hold(self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState) -> Pick:
        """A standing segment (or a turn on the spot): the database's standing pose
        (standing.py) held where the character stands, turned from its facing to the
        segment's over the segment; the blender fills the seams as at any other pick."""
        a = self.arrays
        pose = self.search.standing_pose()
        n = self._planned_frames(frames, state)
        fs = state.follow
        facings = eased_yaw(fs.facing, seg.facing, n) if frames.action in TURN_ACTIONS else np.full(n, fs.facing)
        here = np.array([fs.x, fs.z])
        origin, facing0 = a.origin[pose.frame], float(a.facing[pose.frame])
        rows = []
        for f in facings:
            rotation, translation = ground_transform_between(origin, facing0, here, float(f))
            rows.append((rotation, float(translation[0]), float(translation[1])))
        turned = float(wrap_angle_deg(facings[-1] - fs.facing))
        what = f"turned {turned:+.0f} deg on the spot" if frames.action in TURN_ACTIONS else "held"
        info = a.clips[pose.clip_id]
        pick = Pick(
            segment_index=frames.index,
            clip=ClipRef(
                db_version=a.db_version,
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
        state.next_frame = pose.frame + 1 if pose.frame + 1 < int(a.clip_stop[pose.clip_id]) else None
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
            self.busy = self.busy_by_segment.at(k)
            yield from self._segment(frames, seg, state, rng)

    def _segment(
        self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState, rng: np.random.Generator
    ) -> Generator[Pick, None, None]:
        """One segment's picks: the standing pose held, or steps (search, length, placement,
        pick) until it ends (SegmentEnd)."""
        end = self._segment_end(frames, seg, state)
        cands = self.search.candidates(frames.text, frames.kind)
        if self._holds_standing_pose(frames, end, cands):
            yield self._hold(frames, seg, state)
            return
        layer, warnings = self._layer(frames, cands)
        seg = self._begin(frames, seg, state, end, warnings)
        played = 0
        first_pick = True
        rate_warned = False
        while played < end.cap:
            remaining = end.cap - played
            q = self.query(state, seg, frames.kind)
            choice = self._choose_frame(q, frames, seg, state, end, cands, remaining, rng)
            rate, rate_warning = self._playback_rate(choice.frame, frames, seg, end, state, remaining)
            if rate_warning is not None and not rate_warned:
                warnings, rate_warned = [*warnings, rate_warning], True
            n = self._step_length(frames.kind, choice.frame, remaining, rate)
            rate = whole_frames_rate(rate, n, self.rate_limits)
            placed = self._place(choice.frame, n, frames.kind, seg, state, end, first_pick, rate)
            if placed.arrived_at is not None:
                n = placed.arrived_at
            played += n
            arrived = placed.arrived_at is not None
            pick_warnings = self._step_warnings(frames, seg, end, warnings, choice, placed, n, played, arrived)
            warnings = []
            yield self._clip_pick(frames, choice, n, placed, state, cands, pick_warnings, layer, played - n, rate)
            state.follow = placed.states[n]
            state.next_frame = int(choice.frame + round(n * rate))
            state.frame += n
            first_pick = False
            if arrived:
                break

    # ------------------------------------------------------------------ a segment's steps
    def _planned_frames(self, frames: SegmentFrames, state: WalkState) -> int:
        """Frames the segment is planned to play from where the walk stands: its planned length,
        or for a fill on the clock up to its planned end frame (at least FILL_MIN_FRAMES)."""
        if self.fills_on_clock and frames.fill and frames.kind == "action":
            return max(FILL_MIN_FRAMES, frames.stop - state.frame)
        return frames.stop - frames.first

    def _segment_end(self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState) -> SegmentEnd:
        planned = self._planned_frames(frames, state)
        on_route = frames.kind == "locomotion" and seg.route.length > self.arrival.radius_m
        moving = on_route and not seg.timed
        late = planned * self.arrival.max_time_factor + self.arrival.extra_s * self.arrays.fps
        return SegmentEnd(on_route, moving, int(math.ceil(late)) if moving else planned)

    @staticmethod
    def _holds_standing_pose(frames: SegmentFrames, end: SegmentEnd, cands: Candidates) -> bool:
        """Standing with no standing caption to match (the text stage substituted one), or a
        turn on the spot (a turning walk held in place under-turns): the standing pose, held
        or turned."""
        if end.on_route:
            return False
        return frames.action in TURN_ACTIONS or (frames.action in STANDING_ACTIONS and bool(cands.warnings))

    def _layer(self, frames: SegmentFrames, cands: Candidates) -> tuple[LayerClip | None, list[str]]:
        """The segment's upper-body layer ("waves while walking": one action clip over its
        picks) if it has one, and the warnings its first pick carries."""
        warnings = list(cands.warnings)
        if frames.layer_text is None:
            return None, warnings
        chosen = self.search.layer_clip(frames.layer_text, frames.index)
        return chosen.clip, warnings + chosen.warnings

    def _begin(
        self, frames: SegmentFrames, seg: SegmentRoute, state: WalkState, end: SegmentEnd, warnings: list[str]
    ) -> SegmentRoute:
        """The route the segment is played on, the character set at its start (a segment held
        at its place and not reached is held where the character stands, with a warning)."""
        state.follow.progress = 0.0
        state.follow.paced = 0.0
        if end.on_route:
            return seg
        seg, gap = self._anchor(seg, state)
        if gap is not None:
            warnings.append(
                f"segment {frames.index} ({frames.text!r}) starts {gap:.2f} m from "
                f"{seg.location or 'its place'}: it is held where it starts"
            )
        return seg

    def _choose_frame(
        self, q: np.ndarray, frames: SegmentFrames, seg: SegmentRoute, state: WalkState, end: SegmentEnd,
        cands: Candidates, remaining: int, rng: np.random.Generator,
    ) -> StepChoice:
        """The frame a step plays from: the candidates' search (semantic tier first), fast enough
        for a segment that must arrive, not a clip another character plays in the step's window
        while any other fits, a seeded choice among the nearly best; a locomotion step plays the
        current clip on when that costs about as little."""
        a = self.arrays
        playing = None if state.next_frame is None else int(a.frame_clip[state.next_frame])
        costs, found, searched = self.search.pick_set(
            q, frames.kind, cands, pose=state.next_frame is not None, playing=playing
        )
        if end.moving:
            costs, found = self._fast_enough(costs, found, seg.speed_mps)
        window = (state.frame, state.frame + (self.cfg.step_frames if frames.kind == "locomotion" else remaining))
        costs, found, shared = self._not_busy(costs, found, *window)
        if shared:
            costs, found, searched, shared = self._search_free(q, frames, seg, state, end, cands, window,
                                                               (costs, found, searched))
        cost, chosen = self.search.choose(costs, found, rng)
        nxt = state.next_frame
        if frames.kind == "locomotion" and nxt is not None and self._may_play_on(nxt, costs, seg, end, window) \
                and len(costs):
            cost, chosen = self.search.prefer_continuation(q, nxt, searched, float(costs[0]), cost, chosen)
        return StepChoice(cost, chosen, shared)

    def _search_free(
        self, q: np.ndarray, frames: SegmentFrames, seg: SegmentRoute, state: WalkState, end: SegmentEnd,
        cands: Candidates, window: tuple[int, int], busy_result: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Every frame the search returned is of a clip another character plays in `window` (its
        best K2 frames can all be of one or two clips): the search again over the candidate clips
        nobody else plays then; the busy result (and True) when there are none."""
        free = self.busy.free_mask(cands.clip_ids, *window)
        if not free.any():
            return (*busy_result, True)
        tier = None if cands.tier is None else cands.tier[self.busy.free_mask(cands.tier, *window)]
        clear = replace(cands, clip_ids=cands.clip_ids[free], similarities=cands.similarities[free],
                        captions=[c for c, f in zip(cands.captions, free, strict=True) if f],
                        tier=tier if tier is None or len(tier) else None)
        playing = None if state.next_frame is None else int(self.arrays.frame_clip[state.next_frame])
        costs, found, searched = self.search.pick_set(
            q, frames.kind, clear, pose=state.next_frame is not None, playing=playing)
        if end.moving:
            costs, found = self._fast_enough(costs, found, seg.speed_mps)
        if not len(found):
            return (*busy_result, True)
        return costs, found, searched, False

    def _may_play_on(
        self, next_frame: int, costs: np.ndarray, seg: SegmentRoute, end: SegmentEnd, window: tuple[int, int]
    ) -> bool:
        """Whether the clip playing may go on: fast enough for a segment that must arrive, and
        not played by another character in the step's window."""
        if end.moving and not len(self._fast_enough(costs[:1], np.array([next_frame]), seg.speed_mps, strict=True)[1]):
            return False
        return not self.busy.busy(int(self.arrays.frame_clip[next_frame]), *window)

    def _wanted_speed(self, seg: SegmentRoute, end: SegmentEnd, state: WalkState, remaining: int) -> float | None:
        """The speed a step of a retimed segment (SegmentRoute.retimed) should play at (None for
        any other segment): the stated one, or for a segment that ends on its clock what is left
        of its route over what is left of its time (a start from standing is made up on the way)."""
        if not seg.retimed or not end.on_route or seg.speed_mps <= 0:
            return None
        if end.moving:
            return seg.speed_mps
        return max(seg.route.length - state.follow.progress, 0.0) * self.arrays.fps / max(remaining, 1)

    def _playback_rate(
        self, chosen: int, frames: SegmentFrames, seg: SegmentRoute, end: SegmentEnd, state: WalkState,
        remaining: int,
    ) -> tuple[float, str | None]:
        """(rate, warning or None): the rate a locomotion step plays its clip at: 1, or for a
        retimed segment, the wanted speed over the clip's own (over a step's frames) within the
        configured limits (the wanted speed: _wanted_speed); a rate cut to a limit says the speed
        reached where the story stated one (elsewhere the speed is the plan's, not the user's)."""
        cfg = self.cfg
        speed = self._wanted_speed(seg, end, state, remaining) if frames.kind == "locomotion" else None
        if speed is None:
            return 1.0, None
        own = self._clip_speed(chosen, self.cfg.step_frames)  # over about the frames the step plays
        if own is None or own < 0.1 * seg.speed_mps:  # a standing start: no rate makes it walk
            return 1.0, None
        rate, limited = step_rate(speed, own, self.rate_limits)
        if step_frames_at(self._clip_end(chosen) - chosen, limited) < 1:
            return 1.0, None  # the clip's last frames: too few to play at a rate
        warning = None
        ahead = seg.route.length - state.follow.progress  # the last second slows into the end: no warning
        wanted = speed / own
        if seg.stated_speed and abs(limited - wanted) > cfg.rate_tolerance * wanted and ahead >= speed:
            warning = (f"segment {frames.index} ({frames.text!r}): {speed:.2f} m/s asked; its clip moves "
                       f"at {own:.2f} m/s and plays at {limited:g}x, the limit: about {own * limited:.2f} m/s")
        return rate, warning

    def _step_length(self, kind: str, chosen: int, remaining: int, rate: float = 1.0) -> int:
        """Frames a step plays from `chosen` (before an arrival cuts it): a locomotion step
        (at `rate`, with the frame after it still in the clip), or an action to its clip's end,
        leaving the next action pick a usable length."""
        clip_stop = self._clip_end(chosen)
        if kind == "locomotion":  # at rate 1: clip_stop - 1 - chosen
            return min(self.cfg.step_frames, remaining, step_frames_at(clip_stop - chosen, rate))
        n = min(remaining, clip_stop - 1 - chosen)
        shortest = self.cfg.min_action_frames
        if 0 < remaining - n < shortest <= remaining - shortest:
            n = remaining - shortest
        return n

    def _entered(self, chosen: int, kind: str, seg: SegmentRoute, state: WalkState, first_pick: bool) -> FollowState:
        """The state a step starts from: the character's when its clip plays on; for a new clip,
        the character with the clip's frame turned onto it (a locomotion clip also steered
        toward the route ahead)."""
        fs = state.follow
        if chosen == state.next_frame:
            return fs
        a = self.arrays
        here = np.array([fs.x, fs.z])
        rotation, _ = ground_transform_between(a.origin[chosen], float(a.facing[chosen]), here, fs.facing)
        if kind == "locomotion":
            most = self.cfg.steer_first_deg if first_pick else self.cfg.steer_max_deg
            rotation = self.steer(chosen, self._clip_end(chosen), rotation, state, seg, most)
        facing = float(wrap_angle_deg(a.facing[chosen] + rotation))
        return FollowState(fs.x, fs.z, facing, rotation, fs.progress, fs.turn_rate, fs.paced)

    def _place(
        self, chosen: int, n: int, kind: str, seg: SegmentRoute, state: WalkState, end: SegmentEnd, first_pick: bool,
        rate: float = 1.0,
    ) -> FollowResult:
        """The step's frames (played at `rate`) placed by the path follower: along the route, or
        held at the segment's place and facing; a segment that must arrive stops on arrival."""
        a = self.arrays
        origin, facing = a.origin[chosen : chosen + n + 1], a.facing[chosen : chosen + n + 1]
        if rate != 1.0:
            stop = self._clip_end(chosen)
            origin, facing = retimed_ground(a.origin[chosen:stop], a.facing[chosen:stop], n, rate)
        return follow(
            origin,
            facing,
            self._entered(chosen, kind, seg, state, first_pick),
            seg.route,
            self.follow_params,
            target_facing=None if end.on_route else seg.facing,
            clamp_m=None if end.on_route else self.arrival.anchor_radius_m,
            arrival_radius_m=self.arrival.radius_m if end.moving else None,
            speed_mps=seg.speed_mps if end.on_route else 0.0,
            facing_offset_deg=self._travel_offset(chosen, seg) if end.on_route else 0.0,
            stop_past_end=end.on_route,
        )

    def _travel_offset(self, chosen: int, seg: SegmentRoute) -> float:
        """The turn off the route's facing that makes the clip from `chosen` (its next
        steer_lookahead frames) travel at the angle to its facing that the route asks for."""
        a = self.arrays
        ahead = min(chosen + self.cfg.steer_lookahead, self._clip_end(chosen) - 1)
        travel = clip_travel_angle_deg(a.origin[chosen : ahead + 1], a.facing[chosen : ahead + 1])
        planned = planned_travel_angle_deg(seg.route.points, seg.route.facings)
        return travel_offset_deg(travel, planned, self.cfg.travel_offset_min_deg)

    def _step_warnings(
        self, frames: SegmentFrames, seg: SegmentRoute, end: SegmentEnd, carried: list[str], choice: StepChoice,
        placed: FollowResult, n: int, played: int, arrived: bool,
    ) -> list[str]:
        """The step's warnings: those carried from the segment's start, a clip shared with
        another character, a far match, a missed arrival."""
        out = carried
        if choice.shared:
            clip_id = int(self.arrays.frame_clip[choice.frame])
            out = [
                *out,
                f"segment {frames.index} ({frames.text!r}): another character plays clip {clip_id} at the same "
                "time; no other candidate clip fits here",
            ]
        if choice.cost > self.arrival.far_cost:
            out = [
                *out,
                f"segment {frames.index} ({frames.text!r}): the nearest clip costs {choice.cost:.0f} against the "
                f"query (typically below {self.arrival.far_cost:.0f}); the path follower corrects the rest",
            ]
        if end.moving and not arrived and played >= end.cap:
            fs_end = placed.states[n]
            gap = math.hypot(fs_end.x - seg.route.end[0], fs_end.z - seg.route.end[1])
            out = [
                *out,
                f"segment {frames.index} ({frames.text!r}) did not reach "
                f"{seg.location or 'its end'} within {end.cap / CANONICAL_FPS:.1f} s: {gap:.2f} m short",
            ]
        return out

    def _clip_pick(
        self, frames: SegmentFrames, choice: StepChoice, n: int, placed: FollowResult, state: WalkState,
        cands: Candidates, warnings: list[str], layer: LayerClip | None, offset: int, rate: float = 1.0,
    ) -> Pick:
        """The step as a pick: n frames of the chosen clip (at `rate`: frames start + k * rate,
        stop the frame it plays on from) with the follower's per-frame transforms, starting at
        the character's output frame (layer offset: frames of the segment played before it)."""
        a = self.arrays
        clip_id = int(a.frame_clip[choice.frame])
        local = choice.frame - int(a.clip_start[clip_id])
        transforms = placed.transforms[:n]
        similarity, caption = cands.lookup(clip_id)
        return Pick(
            segment_index=frames.index,
            clip=ClipRef(
                db_version=a.db_version,
                clip_id=clip_id,
                start=local,
                stop=local + round(n * rate),
                rotation_deg=float(transforms[0, 0]),
                translation_m=(float(transforms[0, 1]), float(transforms[0, 2])),
                frame_transforms=[(float(r), float(x), float(z)) for r, x, z in transforms],
                rate=None if rate == 1.0 else rate,
            ),
            output_start_frame=state.frame,
            caption=caption,
            similarity=similarity,
            feature_cost=max(choice.cost, 0.0),
            warnings=warnings,
            layer=None if layer is None else layer.model_copy(update={"offset": offset}),
        )


__all__ = [
    "MotionSearch", "SegmentEnd", "SegmentRoute", "SegmentWalker", "StepChoice", "WalkArrays", "WalkCheckpoint",
    "WalkState", "segment_routes",
]
