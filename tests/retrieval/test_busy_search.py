"""Another character's clips over the frames it plays them (BusyClip): when every frame the
search returned is of a busy clip (its best K2 frames can all be of one or two clips), the
walker searches the free candidates again rather than playing a busy one."""

from __future__ import annotations

from evaluation.paper_paths import path_plan
from proto.v1.retrieval import BusyClip


def test_a_walk_plays_the_one_free_candidate_when_the_best_are_all_busy(matcher) -> None:
    plan = path_plan("circle", duration_s=12.0)
    plan = plan.model_copy(update={"segments": plan.segments[:1], "duration_s": plan.segments[0].end_s})
    walk = plan.segments[0]
    candidates = [int(c) for c in matcher.candidates(walk.text, walk.kind).clip_ids]
    alone = list(matcher.match_plan(plan, seed=1))
    free = next(c for c in reversed(candidates) if c not in {p.clip.clip_id for p in alone})
    busy = [BusyClip(clip_id=c, start_frame=0, stop_frame=100_000) for c in candidates if c != free]
    avoided = list(matcher.match_plan(plan, seed=1, exclude=busy))
    assert {p.clip.clip_id for p in avoided} == {free}
    assert not any("another character plays" in w for p in avoided for w in p.warnings)
