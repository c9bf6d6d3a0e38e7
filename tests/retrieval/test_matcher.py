"""The matcher on the full database: coverage, alignment, determinism, text stage, speed."""

from __future__ import annotations

import types

import numpy as np
import pytest

from evaluation.paper_paths import path_plan, render_picks, segment_bounds
from motiondb.database import clip_ref_motion
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import Pick, StartPose
from services.retrieval.domain import PlanError
from services.retrieval.domain.search import bruteforce_search


def _story_plan() -> Plan:
    walk = path_plan("circle", duration_s=12.0).segments[0]  # 15.7 m at 1.3 m/s
    end = walk.path[-1]
    wave = Segment(
        index=1,
        text="wave the right hand",
        kind="action",
        action="wave-right-hand",
        start_s=12.0,
        end_s=17.5,
        path=[end],
        facing=[walk.facing[-1]],
        duration_source="story",
    )
    run = Segment(
        index=2,
        text="run",
        kind="locomotion",
        action="run",
        gait="run",
        start_s=17.5,
        end_s=20.0,
        path=[[end[0], end[1] + 2.5 * k / 30] for k in range(76)],
        facing=[0.0] * 76,
        duration_source="path",
    )
    return Plan(
        scene="test",
        duration_s=20.0,
        backend="rules",
        start_position=walk.path[0],
        start_facing=walk.facing[0],
        segments=[walk, wave, run],
    )


def test_picks_tile_the_output_and_segments_end_on_arrival(matcher) -> None:
    plan = _story_plan()
    picks = list(matcher.match_plan(plan, seed=1))
    at = 0
    for p in picks:
        assert p.output_start_frame == at
        assert p.clip.db_version == matcher.db.version
        assert 0 <= p.clip.start < p.clip.stop <= matcher.db.clips[p.clip.clip_id].nframes
        assert p.clip.frame_transforms is not None and len(p.clip.frame_transforms) == p.nframes
        at += p.nframes
    assert [p.segment_index for p in picks] == sorted(p.segment_index for p in picks)
    hip, _ = render_picks(matcher.db, picks)
    bounds = segment_bounds(picks, len(plan.segments))
    # the stated action holds to the frame; locomotion ends when the hip is at the end point
    assert bounds[1][1] - bounds[1][0] == round(5.5 * 30)
    for index in (0, 2):
        end = np.asarray(plan.segments[index].path[-1])
        assert np.linalg.norm(hip[bounds[index][1] - 1] - end) <= matcher.config.arrival.radius_m + 1e-9
        # ... and not before: the frame before it was farther
        assert np.linalg.norm(hip[bounds[index][1] - 2] - end) > matcher.config.arrival.radius_m
    # the action's hip stays at its place
    place = np.asarray(plan.segments[1].path[0])
    a, b = bounds[1]
    assert np.linalg.norm(hip[a:b] - place, axis=1).max() <= matcher.config.arrival.anchor_radius_m + 0.2


def test_a_stated_duration_with_no_destination_holds_to_the_frame(matcher) -> None:
    # "walks around for 12 seconds": no place to arrive at, so the clock ends it
    plan = _story_plan()
    plan.segments[0] = plan.segments[0].model_copy(update={"duration_source": "story", "location": None})
    picks = list(matcher.match_plan(plan, seed=1))
    bounds = segment_bounds(picks, len(plan.segments))
    assert bounds[0] == (0, 12 * 30)
    # with a destination the same walk ends when the character arrives instead
    plan.segments[0] = plan.segments[0].model_copy(update={"location": "fountain"})
    arrived = segment_bounds(list(matcher.match_plan(plan, seed=1)), len(plan.segments))
    hip, _ = render_picks(matcher.db, list(matcher.match_plan(plan, seed=1)))
    end = np.asarray(plan.segments[0].path[-1])
    assert np.linalg.norm(hip[arrived[0][1] - 1] - end) <= matcher.config.arrival.radius_m + 1e-9


def test_the_hip_stays_in_the_corridor_of_the_path(matcher) -> None:
    plan = path_plan("square", duration_s=16.0)
    picks = list(matcher.match_plan(plan, seed=0))
    hip, _ = render_picks(matcher.db, picks)
    path = np.asarray(plan.segments[0].path)
    # distance from each hip sample to the polyline (dense: 30 samples a second)
    dist = np.min(np.linalg.norm(hip[:, None, :] - path[None, :, :], axis=-1), axis=1)
    assert dist.max() <= matcher.config.follow.max_distance_m + 0.05


def test_it_is_a_generator_and_bad_plans_fail_before_the_first_pick(matcher) -> None:
    stream = matcher.match_plan(_story_plan(), seed=0)
    assert isinstance(stream, types.GeneratorType)
    assert isinstance(next(stream), Pick)
    bad = _story_plan()
    bad.segments[1].text = ""
    with pytest.raises(PlanError) as err:
        matcher.match_plan(bad)
    assert err.value.field == "plan.segments[1].text"
    with pytest.raises(PlanError) as err:
        matcher.match_plan(_story_plan(), start=StartPose(clip_id=10**6, frame=0))
    assert err.value.field == "start.clip_id"


def test_same_seed_same_picks(matcher) -> None:
    a = [p.model_dump() for p in matcher.match_plan(_story_plan(), seed=7)]
    b = [p.model_dump() for p in matcher.match_plan(_story_plan(), seed=7)]
    c = [p.model_dump() for p in matcher.match_plan(_story_plan(), seed=8)]
    assert a == b
    assert a != c


def test_each_pick_continues_where_the_previous_left_off(matcher) -> None:
    plan = _story_plan()
    picks = list(matcher.match_plan(plan, seed=3))
    db = matcher.db

    def placed(ref, start, stop, transforms):
        return clip_ref_motion(db, ref.clip_id, start, stop, ref.rotation_deg, ref.translation_m, transforms)

    first = placed(picks[0].clip, picks[0].clip.start, picks[0].clip.stop, picks[0].clip.frame_transforms)
    np.testing.assert_allclose(first.root_positions[0, [0, 2]], plan.start_position, atol=1e-6)
    for prev, nxt in zip(picks, picks[1:], strict=False):
        ref = prev.clip
        # the frame after `prev`, placed by prev's last transform, is where `nxt` starts, up to
        # one frame of the path follower's bounded correction
        after = placed(ref, ref.stop, ref.stop + 1, [ref.frame_transforms[-1]])
        start = placed(nxt.clip, nxt.clip.start, nxt.clip.start + 1, [nxt.clip.frame_transforms[0]])
        gap = np.linalg.norm(start.root_positions[0, [0, 2]] - after.root_positions[0, [0, 2]])
        assert gap <= 0.02
        # per frame, the corrections are small: no pick jumps inside itself
        steps = np.linalg.norm(
            np.diff(placed(ref, ref.start, ref.stop, ref.frame_transforms).root_positions, axis=0), axis=1
        )
        assert steps.max() < 0.3  # metres per frame: faster than any dash


def test_segments_get_clips_that_say_what_the_text_says(matcher) -> None:
    picks = list(matcher.match_plan(_story_plan(), seed=0))
    contents = {i: {matcher.db.clips[p.clip.clip_id].content for p in picks if p.segment_index == i} for i in range(3)}
    assert contents[0] <= {"walk", "walk-turn-left", "walk-turn-right"}
    assert contents[1] <= {"wave-right-hand"}
    assert contents[2] <= {"run"}
    for p in picks:
        if p.segment_index == 1:
            assert p.clip.start < matcher.config.matching.action_start_window
            assert p.similarity > 0.9


def test_unmatched_text_says_so_and_falls_back(matcher) -> None:
    plan = _story_plan()
    plan.segments[0].text = "sit on the sofa"
    plan.segments[1].text = "sit on the sofa"
    picks = list(matcher.match_plan(plan, seed=0))
    loco = next(p for p in picks if p.segment_index == 0)
    act = next(p for p in picks if p.segment_index == 1)
    assert loco.warnings and loco.warnings[0].startswith("no clip matches 'sit on the sofa'; nearest: '")
    assert "using 'walk' instead" in loco.warnings[0]
    assert act.warnings and "using the nearest clips" in act.warnings[0]
    later = [p for p in picks if p.segment_index == 0][1:]
    assert not any(w.startswith("no clip matches") for p in later for w in p.warnings)  # said once per segment


def test_vocabulary_is_the_distinct_captions(matcher) -> None:
    vocab = matcher.vocabulary()
    assert vocab == sorted(set(vocab))
    assert {"walk", "run", "bow"} <= set(vocab)
    assert len(vocab) == len({c for clip in matcher.db.clips for c in clip.captions})


def test_faiss_agrees_with_bruteforce(matcher) -> None:
    """The index finds what an exhaustive search finds. How much faster it is is a benchmark's
    question (bench/bench_retrieval.py reports the speedup), not a test's: wall-clock ratios on a
    shared CI machine fail for reasons unrelated to the code."""
    rng = np.random.default_rng(0)
    cands = matcher.candidates("walk", "locomotion")
    mask = matcher.allowed["locomotion"] & np.isin(matcher.db.frame_clip, cands.clip_ids)
    frames = rng.choice(np.flatnonzero(matcher.allowed["locomotion"]), 8)
    for f in frames:
        q = matcher.normalised[f]
        costs, found = matcher.search(q, "locomotion", cands.clip_ids)
        bcosts, bfound = bruteforce_search(matcher.normalised, matcher.weights["locomotion"] ** 2, q, mask, len(found))
        np.testing.assert_allclose(costs[:5], bcosts[:5], rtol=1e-3, atol=1e-4)


def test_rendered_picks_have_the_picks_length(matcher) -> None:
    picks = list(matcher.match_plan(path_plan("square", duration_s=16.0), seed=0))
    hip, heights = render_picks(matcher.db, picks)
    n = sum(p.nframes for p in picks)
    assert hip.shape == (n, 2) and heights.shape == (n, 4)


def test_a_slow_gait_arrives_late_and_a_fast_path_is_capped_with_a_warning(matcher) -> None:
    # 20 m of square "walked" in 5 s: 4 m/s is no walk; the walk takes as long as it needs
    plan = path_plan("square", duration_s=5.0)
    picks = list(matcher.match_plan(plan, seed=0))
    n = sum(p.nframes for p in picks)
    assert n > 150
    cap = 150 * matcher.config.arrival.max_time_factor + matcher.config.arrival.extra_s * 30
    if n >= cap:
        assert any("did not reach" in w for p in picks for w in p.warnings)


def test_continuations_carry_their_placement(matcher) -> None:
    from services.retrieval.domain.matcher import is_continuation

    plan = path_plan("square", duration_s=16.0)  # straight legs: clips play on
    picks = list(matcher.match_plan(plan, seed=0, start=StartPose(clip_id=1700, frame=40)))
    pairs = [(a, b) for a, b in zip(picks, picks[1:], strict=False) if is_continuation(a, b)]
    assert len(pairs) >= len(picks) // 3, "most picks on straight legs should play on in the same clip"
    for a, b in pairs:
        last, first = np.asarray(a.clip.frame_transforms[-1]), np.asarray(b.clip.frame_transforms[0])
        assert abs((first[0] - last[0] + 180.0) % 360.0 - 180.0) < 5.0  # degrees: one frame of yaw correction


@pytest.mark.parametrize(
    ("text", "kind", "contents"),
    [
        ("kick", "action", {"kick"}),  # one take in the database: it must survive
        ("wave the right hand", "action", {"wave-right-hand"}),  # not the left (MiniLM: 0.97)
        ("walk", "locomotion", {"walk", "walk-turn-left", "walk-turn-right"}),  # turns for curves
    ],
)
def test_text_candidates(matcher, text: str, kind: str, contents: set[str]) -> None:
    cands = matcher.candidates(text, kind)
    assert {matcher.db.clips[c].content for c in cands.clip_ids} == contents
