"""The semantic tier: among the wide text candidates, the clips captioned as the segment says
win unless they cannot follow the path (services/retrieval/config.yaml `semantic_tier`)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from evaluation.paper_paths import path_plan
from motiondb.captions import captions_for
from proto.v1.plan import Plan, Segment


def _straight_plan(text: str, action: str, speed_mps: float, travel_deg: float, facing_deg: float) -> Plan:
    """One 2.5 s locomotion segment from the origin along travel_deg (0 = +Z), facing facing_deg."""
    n = 75
    d = np.array([np.sin(np.radians(travel_deg)), np.cos(np.radians(travel_deg))])
    path = [[float(x), float(z)] for x, z in (d[None, :] * speed_mps * np.arange(n + 1)[:, None] / 30)]
    seg = Segment(
        index=0, text=text, kind="locomotion", action=action, gait="walk" if "walk" in action else "run",
        start_s=0.0, end_s=n / 30, path=path, facing=[facing_deg] * (n + 1), duration_source="story",
    )
    return Plan(scene="test", duration_s=n / 30, backend="rules", start_position=path[0], start_facing=facing_deg,
                segments=[seg])


def _frame_labels(matcher, picks) -> list[tuple[str, str]]:
    out = []
    for p in picks:
        clip = matcher.db.clips[p.clip.clip_id]
        out += [(clip.content, clip.style)] * (p.clip.stop - p.clip.start)
    return out


def _share(labels: list[tuple[str, str]], content: str, styles: set[str]) -> float:
    return float(np.mean([c == content and s in styles for c, s in labels]))


def _clip_path_plan(matcher, text: str, action: str, clip_id: int, offset: int = 30, n: int = 75) -> Plan:
    """One locomotion segment along the ground path and facing of frames offset..offset+n of a clip."""
    f = matcher.db.clips[clip_id].start + offset + np.arange(n + 1)
    path = [[float(x), float(z)] for x, z in matcher.store.origin[f]]
    facing = [float(a) for a in matcher.store.facing[f]]
    seg = Segment(
        index=0, text=text, kind="locomotion", action=action, gait="walk", start_s=0.0, end_s=n / 30,
        path=path, facing=facing, duration_source="story",
    )
    return Plan(scene="test", duration_s=n / 30, backend="rules", start_position=path[0], start_facing=facing[0],
                segments=[seg])


@pytest.mark.parametrize("style", ["angry", "chimpira"])
def test_walk_backwards_in_a_style_picks_that_walk_back(matcher, style: str) -> None:
    text = captions_for("walk-back", style)[0]  # what the scheduler writes: "walk backwards angrily"
    cands = matcher.candidates(text, "locomotion")
    (take,) = [c.id for c in matcher.db.clips if c.content == "walk-back" and c.style == style]
    # the one take is not rejected as an outlier among ~200 walks (the thug's was, before the tier)
    assert take in cands.clip_ids
    assert cands.tier.tolist() == [take]
    # a path that take can follow: the tier wins although other walk-back takes fit it too
    labels = _frame_labels(matcher, matcher.match_plan(_clip_path_plan(matcher, text, "walk-back", take), seed=0))
    assert _share(labels, "walk-back", {style}) > 0.5, labels[::15]
    # on a straight backwards path it leads where the takes that follow better are within
    # the tolerance; every pick is a backwards walk either way
    plan = _straight_plan(text, "walk-back", 0.75, 180.0, 0.0)
    assert {c for c, _ in _frame_labels(matcher, matcher.match_plan(plan, seed=0))} == {"walk-back"}


def test_run_happily_picks_happy_runs(matcher) -> None:
    plan = path_plan("circle", duration_s=8.0)  # 2 m/s round a 5 m circle
    plan.segments[0].text = captions_for("run", "happy")[0]
    labels = _frame_labels(matcher, matcher.match_plan(plan, seed=0))
    # without the tier: happy walks and walk-backs (closer turns) took all of it
    assert _share(labels, "run", {"happy"}) > 0.8, sorted(set(labels))


def test_plain_walk_tier_is_the_normal_walks_and_curves_still_turn(matcher) -> None:
    cands = matcher.candidates("walk", "locomotion")
    assert {(matcher.db.clips[c].content, matcher.db.clips[c].style) for c in cands.tier} == {("walk", "normal")}
    labels = _frame_labels(matcher, matcher.match_plan(path_plan("circle", duration_s=10.0), seed=0))
    turning = np.mean([c in ("walk-turn-left", "walk-turn-right") for c, _ in labels])
    assert turning > 0.2  # the tier alone cannot follow the curve: the wide set still decides there
    assert all(c in ("walk", "walk-turn-left", "walk-turn-right") for c, _ in labels)


def test_tier_falls_back_beyond_the_tolerance(matcher) -> None:
    """relative = absolute = 0: the tier wins only where it is as good as the whole set."""
    strict = copy.copy(matcher)
    strict.config = matcher.config.model_copy(deep=True)
    strict.config.semantic_tier.relative["locomotion"] = 0.0
    strict.config.semantic_tier.absolute["locomotion"] = 0.0
    cands = matcher.candidates("walk", "locomotion")
    rng = np.random.default_rng(3)
    frames = rng.choice(np.flatnonzero(matcher.allowed["locomotion"]), 6)
    tier_wins = 0
    for f in frames:
        q = matcher.normalised[f]
        wide_costs, _ = matcher.search(q, "locomotion", cands.clip_ids)
        costs, _, searched = strict.pick_set(q, "locomotion", cands)
        assert costs[0] == pytest.approx(wide_costs[0], rel=1e-5, abs=1e-5)
        loose_costs, _, loose_searched = matcher.pick_set(q, "locomotion", cands)
        assert loose_costs[0] <= wide_costs[0] * (1 + matcher.config.semantic_tier.relative["locomotion"]) + 1e-4
        tier_wins += loose_searched is cands.tier
    assert tier_wins >= 1


def test_no_tier_section_means_no_tier(matcher) -> None:
    plain = copy.copy(matcher)
    plain.config = matcher.config.model_copy(update={"semantic_tier": None})
    plain._candidates = type(matcher._candidates)()
    assert plain.candidates("walk happily", "locomotion").tier is None
