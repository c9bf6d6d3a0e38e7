"""Segment text is the clip caption (motiondb.captions), and turning walks are planned as such."""

from __future__ import annotations

import numpy as np
import pytest

from motiondb.captions import captions_for
from services.scheduler.domain.vocabulary import ALL_ACTIONS, STYLE_ALIASES, STYLES, segment_text

OPEN = {"name": "open", "bounds": {"min": [-20, -20], "max": [20, 20]},
        "start": {"position": [0, 0], "facing": 0}, "locations": [{"name": "post", "position": [0, 8]}]}


def test_every_action_and_style_has_its_caption():
    for action in ALL_ACTIONS:
        for style in STYLES:
            assert segment_text(action, style) == captions_for(action, style)[0]
        assert segment_text(action, None) == captions_for(action, "normal")[0]
    for alias, canonical in STYLE_ALIASES.items():  # dataset-2 spellings land on the same words
        assert segment_text("walk", alias) == captions_for("walk", alias)[0]
        assert canonical in STYLES


@pytest.mark.parametrize(
    ("story", "action", "style", "text"),
    [
        ("She walks backwards timidly for 3 seconds.", "walk-back", "not-confident", "walk backwards timidly"),
        ("He walks to the left like a child for 2 seconds.", "walk-left", "childish",
         "walk sideways to the left childishly"),
        ("An old man walks to the post.", "walk", "old", "walk like an old person"),
        ("He runs happily to the post.", "run", "happy", "run happily"),
        ("She says bye.", "bye", None, "wave goodbye"),
        ("He walks backwards like a thug for 2 seconds.", "walk-back", "chimpira", "walk backwards like a thug"),
    ],
)
def test_segment_text_is_the_clip_caption(scheduler, story, action, style, text):
    (seg,) = scheduler.plan(story, OPEN).segments
    assert (seg.action, seg.style, seg.text) == (action, style, text)


@pytest.mark.parametrize(("side", "turn"), [("left", 90.0), ("right", -90.0)])
def test_walks_and_turns_is_a_turning_walk(scheduler, side, turn):
    plan = scheduler.plan(f"He walks and turns {side} for 2.5 seconds. Then he walks to the post.", OPEN)
    first = plan.segments[0]
    assert first.kind == "locomotion" and first.action == f"walk-turn-{side}"
    assert first.text == f"walk and turn {side}"
    assert first.end_s == pytest.approx(2.5)
    change = (first.facing[-1] - first.facing[0] + 180) % 360 - 180
    assert change == pytest.approx(turn, abs=6.0)  # a quarter turn; + = left (heading 0 = +Z, 90 = +X)
    d = np.diff(np.asarray(first.path), axis=0)
    assert np.all(np.linalg.norm(d, axis=1) > 0)  # it moves all the way, not a sidestep
    assert plan.segments[1].path[0] == pytest.approx(first.path[-1])  # the next walk starts where it ended
    assert plan.segments[1].location == "post"
