"""The walker's interface: it walks a plan with the searches of MotionSearch and the read-only
WalkArrays alone, and gives the matcher's own picks that way."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from evaluation.paper_paths import path_plan
from motioncore.character import wrap_angle_deg
from proto.v1.plan import Plan, Segment, SegmentLayer
from services.retrieval.domain.path_follower import FollowState
from services.retrieval.domain.plan_track import plan_track
from services.retrieval.domain.segment_walker import SegmentWalker, WalkArrays, WalkState, segment_routes


class SearchOnly:
    """The matcher seen through MotionSearch's methods only (anything else the walker reached
    for would raise AttributeError); counts the calls by name."""

    def __init__(self, matcher) -> None:
        self._matcher = matcher
        self.calls: Counter[str] = Counter()

    def _call(self, name: str, *args, **kwargs):
        self.calls[name] += 1
        return getattr(self._matcher, name)(*args, **kwargs)

    def candidates(self, text, kind):
        return self._call("candidates", text, kind)

    def pick_set(self, q, kind, cands, *, pose=True, playing=None):
        return self._call("pick_set", q, kind, cands, pose=pose, playing=playing)

    def choose(self, costs, frames, rng):
        return self._call("choose", costs, frames, rng)

    def prefer_continuation(self, q, next_frame, clip_ids, best, cost, chosen):
        return self._call("prefer_continuation", q, next_frame, clip_ids, best, cost, chosen)

    def layer_clip(self, text, segment_index):
        return self._call("layer_clip", text, segment_index)

    def standing_pose(self):
        return self._call("standing_pose")


def _plan() -> Plan:
    """A walk on a circle waving, a turn on the spot (the standing pose), a run."""
    walk = path_plan("circle", duration_s=12.0).segments[0]
    walk = walk.model_copy(update={"layer": SegmentLayer(action="wave-right-hand", text="wave")})
    end, facing = walk.path[-1], walk.facing[-1]
    turn = Segment(index=1, text="turn left", kind="action", action="walk-turn-left", start_s=12.0, end_s=14.0,
                   path=[end], facing=[float(wrap_angle_deg(facing + 90.0))], duration_source="default")
    run = Segment(index=2, text="run", kind="locomotion", action="run", gait="run", start_s=14.0, end_s=16.5,
                  path=[[end[0], end[1] + 2.5 * k / 30] for k in range(76)], facing=[0.0] * 76,
                  duration_source="path")
    return Plan(scene="test", duration_s=16.5, backend="rules", start_position=walk.path[0],
                start_facing=walk.facing[0], segments=[walk, turn, run])


def test_the_walker_needs_only_the_search_and_the_arrays(matcher) -> None:
    plan = _plan()
    track = plan_track(plan, max_text_chars=matcher.max_text_chars, max_duration_s=matcher.max_plan_s)
    start = WalkState(FollowState(*plan.start_position, plan.start_facing, 0.0), None)
    search = SearchOnly(matcher)
    walker = SegmentWalker(search, matcher.walk_arrays, matcher.config)
    picks = list(walker.picks(track, segment_routes(plan, track), start, np.random.default_rng(4)))
    assert [p.model_dump() for p in picks] == [p.model_dump() for p in matcher.match_plan(plan, seed=4)]
    # every search of the interface was asked for: the plan walks each path of a segment
    assert set(search.calls) == {"candidates", "pick_set", "choose", "prefer_continuation", "layer_clip",
                                 "standing_pose"}, search.calls
    assert any(p.hold for p in picks) and any(p.layer is not None for p in picks)


def test_the_walk_arrays_are_read_only_views_of_the_matchers(matcher) -> None:
    arrays: WalkArrays = matcher.walk_arrays
    assert np.shares_memory(arrays.normalised, matcher.normalised)
    assert np.shares_memory(arrays.frame_clip, matcher.db.frame_clip)
    assert np.shares_memory(arrays.origin, matcher.store.origin)
    for name in ("normalised", "feature_mean", "feature_scale", "origin", "facing", "frame_clip", "clip_start",
                 "clip_stop"):
        array = getattr(arrays, name)
        assert not array.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            array[0] = array[0]
    assert len(arrays.clips) == len(arrays.clip_start) == len(arrays.clip_stop) == matcher.db.nclips
