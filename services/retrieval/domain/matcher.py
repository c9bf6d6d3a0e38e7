"""The autoregressive matcher (paper Sec. 3.2): text candidates, then motion matching.

For each step of a plan segment:
1. Text stage (cached per text and kind): the top-K1 clips by caption similarity, minus
   outliers (`remove_outliers`; the semantic tier below is exempt), minus clips with no
   frame that may start a pick of this kind.
   A best similarity below text.min_similarity gives a warning and the fallback text.
2. Query: the pose features of the frame that would play next (the continuation of the
   previous pick, or the start pose), with the trajectory group replaced by the plan's target
   at +10/+20/+30 frames in the character's current space. Dynamic target: the drift d =
   (character - plan) at the current frame is carried into the target with weight
   max(0, 1 - k / correction_horizon), so the query steers back onto the plan instead of
   following a copy of it shifted by the accumulated error.
3. Feature search over the candidates' frames (search.FeatureIndex, the kind's weight
   profile), top-K2; the best frame per clip; a seeded random choice among the `choose_among`
   best whose cost is within (1 + cost_tolerance) of the best. Semantic tier first
   (`pick_set`): the candidates captioned as the text says (own caption within
   semantic_tier.margin of the best) are searched alone and win unless their best cost
   exceeds the whole set's by more than the configured tolerance, so the trajectory weight
   chooses among clips of the stated action and style and reaches for the wider set (e.g.
   turning walks for a plain "walk" on a curve) only when these cannot follow the path.
4. Alignment: the chosen frame's character (root on the ground, facing) is moved onto the
   current character by a ground rotation + translation; the frame after the pick becomes
   the next query's pose.
Locomotion steps are `step_frames` long (the last of a segment 0.5 to 1.5 steps); an action
step starts within the first `action_start_window` frames of a clip and plays on to its end.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from collections.abc import Generator, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from motioncore.character import direction_to_angle_deg, ground_transform_between, rotate_ground, wrap_angle_deg
from proto.v1.common import ClipRef
from proto.v1.retrieval import Pick, StartPose
from services.retrieval.domain.artifacts import FeatureStore
from services.retrieval.domain.config import RetrievalConfig
from services.retrieval.domain.features import (
    GROUPS,
    TRAJECTORY_COLUMNS,
    TRAJECTORY_OFFSETS,
    column_weights,
    trajectory_features,
)
from services.retrieval.domain.plan_track import PlanError, PlanTrack, plan_track
from services.retrieval.domain.search import FeatureIndex
from services.retrieval.domain.text_index import TextIndex

log = logging.getLogger("storymotion.retrieval.matcher")

KINDS = ("locomotion", "action")


@dataclass(frozen=True)
class Candidates:
    """The text stage's result for one (text, kind)."""

    text: str  # the text actually matched (the fallback when the segment's text matched nothing)
    clip_ids: np.ndarray  # (K,) int64, after outlier removal
    similarities: np.ndarray  # (K,)
    captions: list[str]
    rejected_outliers: int
    warnings: list[str] = field(default_factory=list)
    tier: np.ndarray | None = None  # (K',) the semantic tier's clip ids (subset); None = the whole set

    def lookup(self, clip_id: int) -> tuple[float, str]:
        at = int(np.flatnonzero(self.clip_ids == clip_id)[0])
        return float(self.similarities[at]), self.captions[at]


@dataclass
class CharacterState:
    position: np.ndarray  # (2,) ground, metres
    facing: float  # degrees
    next_frame: int | None  # database frame whose pose should come next; None = unconstrained
    alignment: tuple[float, np.ndarray] | None = None  # (rotation_deg, translation) of the clip playing


def remove_outliers(descriptors: np.ndarray, mad_threshold: float, min_candidates: int) -> np.ndarray:
    """Keep mask (K,) for candidate descriptors (K, D): reject those whose distance to the
    median descriptor exceeds median + mad_threshold * 1.4826 * MAD of the distances (a robust
    z-score > mad_threshold), unless fewer than min_candidates would remain."""
    k = len(descriptors)
    if k < max(min_candidates, 3):
        return np.ones(k, dtype=bool)
    centre = np.median(descriptors, axis=0)
    dist = np.linalg.norm(descriptors - centre[None, :], axis=1)
    med = np.median(dist)
    mad = np.median(np.abs(dist - med))
    keep = dist <= med + mad_threshold * 1.4826 * max(mad, 1e-9)
    return keep if keep.sum() >= min_candidates else np.ones(k, dtype=bool)


class MotionMatcher:
    def __init__(
        self,
        db,
        store: FeatureStore,
        text_index: TextIndex,
        config: RetrievalConfig,
        *,  # noqa: ANN001
        max_text_chars: int = 200,
        max_plan_s: float = 3600.0,
    ):
        self.db = db
        self.store = store
        self.text = text_index
        self.config = config
        self.max_text_chars = max_text_chars
        self.max_plan_s = max_plan_s
        self.clip_start = np.array([c.start for c in db.clips], dtype=np.int64)
        self.clip_stop = np.array([c.stop for c in db.clips], dtype=np.int64)
        features = np.asarray(store.features, dtype=np.float32)
        self.normalised = ((features - store.mean[None, :]) / store.scale[None, :]).astype(np.float32)  # (N, D)
        frame_in_clip = np.arange(db.nframes) - self.clip_start[db.frame_clip]
        on_stride = frame_in_clip % config.matching.index_stride == 0
        self.allowed = {
            "locomotion": store.valid & on_stride,
            "action": store.valid & on_stride & (frame_in_clip < config.matching.action_start_window),
        }
        self.weights = {kind: column_weights(config.profiles[kind]) for kind in KINDS}
        self.indexes: dict[str, FeatureIndex] = {}
        self.start_indexes: dict[str, FeatureIndex] = {}  # trajectory only: the first pick with no start pose
        traj_w = {kind: self.weights[kind][TRAJECTORY_COLUMNS] for kind in KINDS}
        for kind in KINDS:
            frames = np.flatnonzero(self.allowed[kind])
            self.indexes[kind] = FeatureIndex(
                self.normalised[frames] * self.weights[kind][None, :], frames, db.frame_clip, db.nclips
            )
            self.start_indexes[kind] = FeatureIndex(
                self.normalised[frames][:, TRAJECTORY_COLUMNS] * traj_w[kind][None, :], frames, db.frame_clip, db.nclips
            )
        # clip descriptors for outlier removal: mean z-scored features over the clip's frames
        sums = np.add.reduceat(self.normalised.astype(np.float64), self.clip_start, axis=0)
        self.descriptors = sums / np.maximum(self.clip_stop - self.clip_start, 1)[:, None]
        self._candidates: OrderedDict[tuple[str, str], Candidates] = OrderedDict()
        self._lock = threading.Lock()  # the caches are shared by concurrent requests

    # ---------------------------------------------------------------------------------- text
    def vocabulary(self) -> list[str]:
        """Distinct database captions, sorted."""
        return list(self.store.captions)

    def candidates(self, text: str, kind: str) -> Candidates:
        key = (text, kind)
        with self._lock:
            hit = self._candidates.get(key)
            if hit is not None:
                self._candidates.move_to_end(key)
                return hit
        result = self._text_stage(text, kind)
        with self._lock:
            self._candidates[key] = result
            if len(self._candidates) > self.config.text.cache_size:
                self._candidates.popitem(last=False)
        return result

    def _text_stage(self, text: str, kind: str) -> Candidates:
        cfg = self.config.text
        index = self.indexes[kind]
        matches = self.text.rank_clips(text, cfg.top_k1[kind], cfg.max_candidates, cfg.margin.get(kind, 0.0))
        warnings: list[str] = []
        best = float(matches.similarities[0]) if len(matches.clip_ids) else -1.0
        if best < cfg.min_similarity:
            fallback = cfg.fallback_text.get(kind)
            nearest = matches.captions[0] if matches.captions else "nothing"
            if fallback and fallback != text:
                warnings.append(
                    f"no clip matches {text!r}; nearest: {nearest!r} at {best:.2f}; using {fallback!r} instead"
                )
                matches = self.text.rank_clips(
                    fallback, cfg.top_k1[kind], cfg.max_candidates, cfg.margin.get(kind, 0.0)
                )
                text = fallback
            else:
                warnings.append(
                    f"no clip matches {text!r}; nearest: {nearest!r} at {best:.2f}; using the nearest clips"
                )
        usable = index.has_frames(matches.clip_ids)
        if not usable.any():  # only clips too short to start a pick: widen to the closest usable ones
            wide = self.text.rank_clips(text, self.db.nclips, self.db.nclips)
            usable_wide = index.has_frames(wide.clip_ids)
            matches, usable = wide, usable_wide & (np.cumsum(usable_wide) <= cfg.top_k1[kind])
            warnings.append(
                f"the clips matching {text!r} are too short for a {kind} pick; using the nearest longer ones"
            )
        ids, sims = matches.clip_ids[usable], matches.similarities[usable]
        caps = [c for c, u in zip(matches.captions, usable, strict=True) if u]
        keep = remove_outliers(
            self.descriptors[ids], self.config.outliers.mad_threshold, self.config.outliers.min_candidates
        )
        tier = None
        tier_cfg = self.config.semantic_tier
        if tier_cfg is not None and len(ids):
            # the semantic tier: clips whose own caption says what the text says. They are
            # never outliers: a single "walk backwards like a thug" take among 200 walks
            # is what the noisy-label rule would reject first.
            primary = matches.primary_similarities[usable]
            in_tier = primary >= primary.max() - tier_cfg.margin.get(kind, 0.0) - 1e-5
            keep |= in_tier
            if not in_tier[keep].all():
                tier = ids[keep & in_tier]
        return Candidates(
            text,
            ids[keep],
            sims[keep],
            [c for c, k in zip(caps, keep, strict=True) if k],
            int((~keep).sum()),
            warnings,
            tier,
        )

    # ------------------------------------------------------------------------------ matching
    def query(self, state: CharacterState, track: PlanTrack, frame: int) -> np.ndarray:
        """Normalised query (D,) for a pick starting at output frame `frame`."""
        if state.next_frame is not None:
            q = self.normalised[state.next_frame].copy()
        else:
            q = np.zeros(self.normalised.shape[1], dtype=np.float32)
        horizon = self.config.matching.correction_horizon
        drift = state.position - track.position(frame)
        future_pos = np.stack(
            [track.position(frame + k) + drift * max(0.0, 1.0 - k / horizon) for k in TRAJECTORY_OFFSETS]
        )
        future_facing = np.array([track.facing_at(frame + k) for k in TRAJECTORY_OFFSETS])
        traj = trajectory_features(
            state.position[None, :], np.array([state.facing]), future_pos[None], future_facing[None]
        )[0]
        cols = TRAJECTORY_COLUMNS
        q[cols] = (traj - self.store.mean[cols]) / self.store.scale[cols]
        return q

    def search(
        self, q: np.ndarray, kind: str, clip_ids: np.ndarray, *, pose: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """(costs, frames) best first. Without pose (no start pose) only trajectory counts."""
        k2 = self.config.matching.top_k2
        if pose:
            return self.indexes[kind].search(q * self.weights[kind], clip_ids, k2)
        cols = TRAJECTORY_COLUMNS
        return self.start_indexes[kind].search(q[cols] * self.weights[kind][cols], clip_ids, k2)

    def pick_set(
        self, q: np.ndarray, kind: str, cands: Candidates, *, pose: bool = True, playing: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(costs, frames, clip ids searched): the semantic tier's search when its best cost is
        within semantic_tier's tolerance of the whole set's best, else the whole set's.

        The whole set's best is taken over clips other than `playing` (the clip whose next
        frame is the query pose): playing on costs almost nothing, so a wrong clip already
        playing would otherwise always beat a tier clip that has to be entered, whatever the
        path. When the top-K2 frames are all of that clip, the K2-th cost bounds the rest."""
        costs, frames = self.search(q, kind, cands.clip_ids, pose=pose)
        tier_cfg = self.config.semantic_tier
        if cands.tier is None or tier_cfg is None or not len(costs):
            return costs, frames, cands.clip_ids
        tier_costs, tier_frames = self.search(q, kind, cands.tier, pose=pose)
        if not len(tier_costs):
            return costs, frames, cands.clip_ids
        others = costs if playing is None else costs[self.db.frame_clip[frames] != playing]
        wide = max(float(others[0] if len(others) else costs[-1]), 0.0)
        allowed = tier_cfg.relative.get(kind, 0.0) * wide + tier_cfg.absolute.get(kind, 0.0)
        if float(tier_costs[0]) - wide <= allowed + 1e-6:
            return tier_costs, tier_frames, cands.tier
        return costs, frames, cands.clip_ids

    def choose(self, costs: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> tuple[float, int]:
        cfg = self.config.matching
        clips = self.db.frame_clip[frames]
        _, first = np.unique(clips, return_index=True)
        first = np.sort(first)  # best frame of each clip, best first
        best = float(costs[first[0]])
        close = [i for i in first[: cfg.choose_among] if costs[i] <= best * (1 + cfg.cost_tolerance) + 1e-6]
        at = close[int(rng.integers(len(close)))]
        return float(costs[at]), int(frames[at])

    def prefer_continuation(
        self, q: np.ndarray, next_frame: int, clip_ids: np.ndarray, best: float, cost: float, chosen: int
    ) -> tuple[float, int]:
        """Keep playing the current clip when it is among clip_ids (the set the pick was made
        from) and its next frame costs at most best * (1 + continue_tolerance): fewer
        transitions for the blender at a small tracking price (the usual motion-matching
        hysteresis)."""
        tolerance = self.config.matching.continue_tolerance
        if tolerance <= 0 or not self.store.valid[next_frame]:
            return cost, chosen
        if not np.any(clip_ids == self.db.frame_clip[next_frame]):
            return cost, chosen
        w = self.weights["locomotion"]
        own = float(np.square((self.normalised[next_frame] - q) * w).sum())
        return (own, int(next_frame)) if own <= best * (1 + tolerance) + 1e-6 else (cost, chosen)

    def steer(
        self, chosen: int, clip_stop: int, rotation: float, state: CharacterState, track: PlanTrack, frame: int
    ) -> tuple[float, np.ndarray]:
        """Turn a newly entered locomotion clip towards the plan: (rotation_deg, translation).

        Aligning a clip to the character's current facing only lets it turn as much as some
        captured clip turns, and some gaits have no turning takes at all (Bandai's runs are
        straight lines), so the dynamic target alone cannot bring the character back. Here
        the clip's displacement over the next `steer_lookahead` frames is rotated by at most
        `steer_max_deg` to point from the character to where the plan is at that time (the
        usual motion-matching root adjustment); the start frame stays on the character. The
        blender's transition hides the yaw change.
        """
        cfg = self.config.matching
        origin = self.store.origin
        translation = state.position - rotate_ground(origin[chosen], rotation)
        if cfg.steer_max_deg <= 0:
            return rotation, translation
        ahead = min(chosen + cfg.steer_lookahead, clip_stop - 1)
        moves = rotate_ground(origin[ahead] - origin[chosen], rotation)
        wanted = track.position(frame + (ahead - chosen)) - state.position
        if np.linalg.norm(moves) < 0.2 or np.linalg.norm(wanted) < 0.2:  # standing, or already there
            return rotation, translation
        delta = float(wrap_angle_deg(direction_to_angle_deg(wanted) - direction_to_angle_deg(moves)))
        delta = float(np.clip(delta, -cfg.steer_max_deg, cfg.steer_max_deg))
        rotation = float(wrap_angle_deg(rotation + delta))
        return rotation, state.position - rotate_ground(origin[chosen], rotation)

    def _start_state(self, plan, track: PlanTrack, start: StartPose | None) -> CharacterState:  # noqa: ANN001
        position = np.asarray(getattr(plan, "start_position", None) or track.position(0), dtype=float)
        facing = getattr(plan, "start_facing", None)
        facing = track.facing_at(0) if facing is None else float(facing)
        if start is None:
            return CharacterState(position, facing, None)
        if not 0 <= start.clip_id < self.db.nclips:
            raise PlanError(
                "start.clip_id", f"unknown clip id {start.clip_id}; the database holds clips 0..{self.db.nclips - 1}"
            )
        info = self.db.clips[start.clip_id]
        if not 0 <= start.frame < info.nframes:
            raise PlanError(
                "start.frame", f"start.frame {start.frame} outside clip {start.clip_id} of {info.nframes} frames"
            )
        return CharacterState(position, facing, info.start + start.frame)

    def match_plan(self, plan, *, seed: int = 0, start: StartPose | None = None) -> Generator[Pick, None, None]:  # noqa: ANN001
        """Validate the plan (PlanError naming the field, raised here, before any pick) and
        return a generator of picks, each yielded as soon as it is made."""
        track = plan_track(plan, max_text_chars=self.max_text_chars, max_duration_s=self.max_plan_s)
        state = self._start_state(plan, track, start)
        return self._picks(track, state, np.random.default_rng(seed))

    def _picks(self, track: PlanTrack, state: CharacterState, rng: np.random.Generator) -> Generator[Pick, None, None]:
        cfg = self.config.matching
        for seg in track.segments:
            cands = self.candidates(seg.text, seg.kind)
            seg_warnings = list(cands.warnings)
            frame = seg.first
            while frame < seg.stop:
                remaining = seg.stop - frame
                q = self.query(state, track, frame)
                playing = None if state.next_frame is None else int(self.db.frame_clip[state.next_frame])
                costs, frames, searched = self.pick_set(
                    q, seg.kind, cands, pose=state.next_frame is not None, playing=playing
                )
                cost, chosen = self.choose(costs, frames, rng)
                # Off the plan, every cost is large and a relative tolerance would let the clip
                # play on forever: re-enter (and so steer) until the character is back.
                near_plan = float(np.linalg.norm(state.position - track.position(frame))) <= cfg.continue_max_drift_m
                if seg.kind == "locomotion" and state.next_frame is not None and len(costs) and near_plan:
                    cost, chosen = self.prefer_continuation(
                        q, state.next_frame, searched, float(costs[0]), cost, chosen
                    )
                clip_id = int(self.db.frame_clip[chosen])
                clip_stop = int(self.clip_stop[clip_id])
                if seg.kind == "locomotion":
                    step = cfg.step_frames
                    n = remaining if remaining <= step + step // 2 and remaining <= TRAJECTORY_OFFSETS[-1] else step
                else:
                    n = min(remaining, clip_stop - 1 - chosen)
                    shortest = cfg.min_action_frames
                    if 0 < remaining - n < shortest <= remaining - shortest:
                        n = remaining - shortest  # leave the next action pick a usable length
                if chosen == state.next_frame and state.alignment is not None:
                    # the clip plays on: keep its alignment bit for bit, so the pick is exactly
                    # contiguous with the previous one (same clip, start = previous stop)
                    rotation, translation = state.alignment
                else:
                    rotation, translation = ground_transform_between(
                        self.store.origin[chosen], float(self.store.facing[chosen]), state.position, state.facing
                    )
                    if seg.kind == "locomotion":
                        rotation, translation = self.steer(chosen, clip_stop, rotation, state, track, frame)
                local = chosen - int(self.clip_start[clip_id])
                similarity, caption = cands.lookup(clip_id)
                yield Pick(
                    segment_index=seg.index,
                    clip=ClipRef(
                        db_version=self.db.version,
                        clip_id=clip_id,
                        start=local,
                        stop=local + n,
                        rotation_deg=float(rotation),
                        translation_m=(float(translation[0]), float(translation[1])),
                    ),
                    output_start_frame=frame,
                    caption=caption,
                    similarity=similarity,
                    feature_cost=max(cost, 0.0),
                    warnings=seg_warnings,
                )
                seg_warnings = []
                after = chosen + n  # < clip_stop: valid frames keep 30 frames of future
                state = CharacterState(
                    rotate_ground(self.store.origin[after], rotation) + translation,
                    float(wrap_angle_deg(self.store.facing[after] + rotation)),
                    int(after),
                    (rotation, translation),
                )
                frame += n


def is_continuation(prev: Pick, nxt: Pick) -> bool:
    """True when `nxt` plays on exactly where `prev` stopped (same clip and alignment)."""
    a, b = prev.clip, nxt.clip
    return (
        a.clip_id == b.clip_id
        and b.start == a.stop
        and a.rotation_deg == b.rotation_deg
        and tuple(a.translation_m) == tuple(b.translation_m)
    )


def coalesce_picks(picks: Iterable[Pick]) -> Iterator[Pick]:
    """Merge runs of contiguous picks (`is_continuation`) into one pick each, so a blender
    only sees real junctions. Holds each pick back until the next one is known (one pick of
    latency); warnings are kept, similarity and cost are those of the run's first pick."""
    run: Pick | None = None
    for pick in picks:
        if run is not None and is_continuation(run, pick):
            run = run.model_copy(
                update={
                    "clip": run.clip.model_copy(update={"stop": pick.clip.stop}),
                    "warnings": run.warnings + pick.warnings,
                }
            )
            continue
        if run is not None:
            yield run
        run = pick
    if run is not None:
        yield run


def profile_summary(config: RetrievalConfig) -> dict:
    return {kind: {g: config.profiles[kind][g] for g in GROUPS} for kind in KINDS}


__all__ = ["CharacterState", "MotionMatcher", "PlanError", "coalesce_picks", "is_continuation", "remove_outliers"]
