"""Open vocabulary: a story's verbs that no rule knows become actions matched to the database's
captions, or warnings naming the nearest captions; nothing is dropped silently."""

from __future__ import annotations

import json
from pathlib import Path

from services.scheduler.domain import Scheduler
from services.scheduler.domain.open_vocabulary import base_form, caption_triggers, verb_forms

SCENE = json.loads((Path(__file__).resolve().parents[2] / "examples" / "scenes" / "park.json").read_text())
CAPTIONS = ["walk", "jump", "dribble a basketball", "do some swordplay", "a person jumps", "kick"]


class WordMatcher:
    """A stand-in for the sentence encoder: similarity = shared words / words (no model)."""

    def nearest(self, text, captions, k):
        words = set(text.split())
        scored = [(c, len(words & set(c.split())) / max(len(words | set(c.split())), 1)) for c in captions]
        return sorted(scored, key=lambda cs: -cs[1])[:k]


def _plan(story: str, matcher=None, vocabulary=CAPTIONS):
    return Scheduler(caption_matcher=matcher).plan(story, SCENE, vocabulary=vocabulary)


def test_caption_verbs_become_actions_with_their_caption():
    plan = _plan("She walks to the bench. Then she jumps twice. After that she dribbles a basketball for "
                 "5 seconds, then does some swordplay.")
    actions = [(s.action, s.text, s.location) for s in plan.segments if s.kind == "action"]
    assert actions == [("jump", "jump", "bench"), ("dribble-a-basketball", "dribble a basketball", "bench"),
                       ("do-some-swordplay", "do some swordplay", "bench")]
    dribble = next(s for s in plan.segments if s.action == "dribble-a-basketball")
    assert dribble.end_s - dribble.start_s == 5.0 and dribble.duration_source == "story"
    assert plan.warnings == []


def test_below_the_floor_is_a_warning_naming_the_nearest_captions():
    plan = _plan("She walks to the bench and juggles three balls. Then she jumps over the puddle.", WordMatcher())
    assert [s.text for s in plan.segments if s.kind == "action"] == []  # 'jump over the puddle' 1/4 < 0.5
    assert any("juggles three balls" in w and "nearest: " in w for w in plan.warnings)
    assert any("'jump over puddle'" in w or "jump over" in w for w in plan.warnings)
    plan = _plan("She walks to the bench and jumps high.", WordMatcher())  # 'jump high' vs 'jump': 0.5
    assert [s.text for s in plan.segments if s.kind == "action"] == ["jump"]


def test_without_a_vocabulary_the_plan_is_as_before():
    story = "She walks to the bench. Then she juggles and jumps."
    plan = Scheduler().plan(story, SCENE)
    assert [s.kind for s in plan.segments] == ["locomotion"] and plan.warnings == []
    assert any("juggles" in w for w in _plan(story).warnings)  # with one, the juggling is named


def test_descriptions_are_not_actions():
    plan = _plan("She is tired. She looks at the fountain. She walks to the bench.")
    assert [s.kind for s in plan.segments] == ["locomotion"] and plan.warnings == []


def test_forms():
    assert verb_forms("dribble") == {"dribble", "dribbles", "dribbled", "dribbling"}
    assert {"hops", "hopping", "hopped"} <= verb_forms("hop") and "carries" in verb_forms("carry")
    assert [base_form(w) for w in ("juggles", "carries", "hopped", "dribbling", "jumps")] == [
        "juggle", "carry", "hop", "dribble", "jump"]
    assert caption_triggers(["do some swordplay", "a person jumps"]) == {"swordplay": "swordplay"}
