"""Scoring rules of the evaluation suite on hand-made inputs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.composition import (
    ACTION_S,
    MAX_VALIDATION_STORIES,
    CompositionStory,
    Requested,
    composition_stories,
    make_stories,
    score_story,
)
from evaluation.quality import joint_jerk, transition_masks, transition_quality


def test_stories_are_seeded_five_actions_of_2_5_s():
    pairs = [
        ("bow", "normal"),
        ("kick", "normal"),
        ("walk", "happy"),
        ("run", "old"),
        ("wave-right-hand", "sad"),
        ("punch", "normal"),
    ]
    a = make_stories(pairs, 3, seed=7)
    assert a == make_stories(pairs, 3, seed=7) and a != make_stories(pairs, 3, seed=8)
    for story in a:
        assert len(story.requested) == 5 and story.text.count("for 2.5 seconds") == 5
        assert [r.start_s for r in story.requested] == [k * ACTION_S for k in range(5)]
        assert len({(r.action, r.style) for r in story.requested}) == 5
    assert "runs like an old person" in " ".join(s.text for s in make_stories(pairs, 20, seed=1))


def test_composition_splits_are_deterministic_and_disjoint():
    pairs = [(a, st) for a in ("bow", "kick", "punch", "wave-right-hand") for st in ("normal", "happy", "old")]
    validation = composition_stories(pairs, 50, "validation")
    test = composition_stories(pairs, 50, "test")
    assert validation == make_stories(pairs, 50, seed=0)  # the stories tuned on so far
    assert test == composition_stories(pairs, 50, "test") and test[:20] == composition_stories(pairs, 20, "test")
    tuned = {s.requested for s in make_stories(pairs, MAX_VALIDATION_STORIES, seed=0)}
    assert len(test) == 50 and not tuned & {s.requested for s in test}
    assert len({s.requested for s in test}) > 40  # drawn, not one story repeated
    with pytest.raises(ValueError, match="split"):
        composition_stories(pairs, 5, "train")
    few = pairs[:6]  # 720 orders of five: validation's first 1,000 stories cover nearly all of them
    with pytest.raises(ValueError, match="too few"):
        composition_stories(few, 500, "test")


def test_score_counts_majority_label_and_timing():
    fps = 30.0
    story = CompositionStory("x", (Requested("bow", "sad", 0.0, 1.0), Requested("kick", "normal", 1.0, 2.0)))
    content = np.array(["bow"] * 24 + ["kick"] * 36, dtype=object)  # bow ends 6 frames early
    style = np.array(["sad"] * 10 + ["happy"] * 14 + ["normal"] * 36, dtype=object)
    s = score_story(None, story, content, style, fps)
    assert s["action_ok"] == [True, True]
    assert s["both_ok"] == [False, True]  # bow is sad on only 10 of 30 frames
    # bow: start 0, end 6 frames early; kick: starts 6 frames early, ends on time
    assert np.allclose(sorted(s["timing_s"]), sorted([0.0, 0.2, 0.2, 0.0]))
    assert s["missed"] == 0
    missing = score_story(None, CompositionStory("y", (Requested("slash", "normal", 0, 1),)), content, style, fps)
    assert missing["missed"] == 1 and missing["action_ok"] == [False]


def test_jerk_is_zero_for_constant_acceleration_and_known_for_a_cubic():
    t = np.arange(40) / 30.0
    quad = np.stack([0.5 * 3.0 * t**2, np.zeros_like(t), np.zeros_like(t)], -1)[:, None, :]
    assert np.allclose(joint_jerk(quad, 30.0), 0.0, atol=1e-6)
    cubic = np.stack([t**3, np.zeros_like(t), np.zeros_like(t)], -1)[:, None, :]
    assert np.allclose(joint_jerk(cubic, 30.0)[1:-2], 6.0)


def test_transition_windows_and_a_pop_shows_up_near_it():
    near, far = transition_masks(100, np.array([50]))
    assert near[43:57].all() and not near[:43].any() and not near[57:].any() and not far[40:60].any() and far[:40].all()
    # a standing figure whose joints jump 10 cm at frame 50: jerk near the transition, none inside
    positions = np.zeros((100, 4, 3))
    positions[:, :, 1] = 1.0
    positions[50:, :, 0] += 0.1
    q = transition_quality(positions, np.array([50]), (0, 1, 2, 3), 30.0)
    assert q["transition"]["jerk_mps3"] > 100 and q["inside"]["jerk_mps3"] == 0.0
