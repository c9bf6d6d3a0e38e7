"""Open vocabulary: a story's verbs that no rule knows become actions matched to the database's
captions, or warnings naming the nearest captions; nothing is dropped silently."""

from __future__ import annotations

import json
from pathlib import Path

from services.scheduler.domain import Scheduler
from services.scheduler.domain.open_vocabulary import base_form, caption_triggers, unknown_verb, verb_forms

SCENE = json.loads((Path(__file__).resolve().parents[2] / "examples" / "scenes" / "park.json").read_text())
CAPTIONS = ["walk", "jump", "dribble a basketball", "do some swordplay", "a person jumps", "kick"]


class WordMatcher:
    """A stand-in for the sentence encoder: similarity = shared words / words (no model)."""

    def __init__(self):
        self.calls = 0

    def nearest_many(self, texts, captions, k):
        self.calls += 1
        out = []
        for text in texts:
            words = set(text.split())
            scored = [(c, len(words & set(c.split())) / max(len(words | set(c.split())), 1)) for c in captions]
            out.append(sorted(scored, key=lambda cs: -cs[1])[:k])
        return out


def _plan(story: str, matcher=None, vocabulary=CAPTIONS):
    return Scheduler(caption_matcher=matcher).plan(story, SCENE, vocabulary=vocabulary)


def test_caption_verbs_become_actions_with_their_caption():
    plan = _plan("She walks to the bench. Then she jumps twice. After that she dribbles a basketball for "
                 "5 seconds, then does some swordplay.")
    actions = [(s.action, s.text, s.location) for s in plan.segments if s.kind == "action"]
    # "jumps twice": two jumps, each a segment (a pick) of its own
    assert actions == [("jump", "jump", "bench"), ("jump", "jump", "bench"),
                       ("dribble-a-basketball", "dribble a basketball", "bench"),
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
    # no caption to compare with: the verbs no rule knows are named, never dropped silently
    assert [s.kind for s in plan.segments] == ["locomotion"]
    # each verb of the parse named: the juggling and the jumping (the place parser named only the first)
    assert len(plan.warnings) == 2 and all("left out" in w for w in plan.warnings)
    assert "juggles" in plan.warnings[0] and "jump" in plan.warnings[1]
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


def test_a_plan_asks_the_matcher_once_for_all_its_open_clauses():
    matcher = WordMatcher()
    plan = _plan("She walks to the bench and juggles three balls. Then she dribbles a basketball. After that she "
                 "does some swordplay.", matcher)
    assert matcher.calls == 1
    assert [s.action for s in plan.segments if s.kind == "action"][-2:] == ["dribble-a-basketball",
                                                                            "do-some-swordplay"]


class CountingEncoder:
    """SentenceTransformer's encode() over a bag of letters: real vectors, counted calls."""

    def __init__(self):
        self.batches: list[list[str]] = []

    def encode(self, texts, **_):
        import numpy as np

        self.batches.append(list(texts))
        out = np.zeros((len(texts), 26))
        for i, t in enumerate(texts):
            for ch in t.lower():
                if "a" <= ch <= "z":
                    out[i, ord(ch) - 97] += 1
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-9)


def test_the_encoder_matcher_batches_and_caches_texts():
    from services.scheduler.domain.open_vocabulary import EncoderCaptionMatcher

    enc = CountingEncoder()
    m = EncoderCaptionMatcher(enc)
    first = m.nearest_many(["jump", "kick it", "jump"], CAPTIONS, 2)
    assert enc.batches == [CAPTIONS, ["jump", "kick it"]]  # captions once, the new texts in one batch
    assert first[0] == first[2] and first[0][0][0] == "jump" and first[1][0][0] == "kick"
    again = m.nearest_many(["kick it", "swordplay"], CAPTIONS, 1)
    assert enc.batches[2:] == [["swordplay"]] and again[0] == first[1][:1]


def test_manner_words_adjectives_and_adverbs_are_never_open_verbs():
    # a sentence-initial "Tired," read like "walked" took the walk's style and left a warning
    for story, style in [("Tired, she goes back to the bench.", "tired"),
                         ("Exhausted, she walks to the bench.", "tired"),
                         ("Furious, he storms off to the bench.", "angry"),
                         ("Nervous, she walks to the bench.", "not-confident"),
                         ("Proudly she walks to the bench.", "proud"),
                         ("Sad, she walks slowly to the bench.", "sad")]:
        plan = _plan(story, WordMatcher())
        assert [(s.kind, s.style) for s in plan.segments] == [("locomotion", style)], story
        assert plan.warnings == [], story
    for clause in ["tired", "delighted", "furious", "happily", "perhaps", "sometimes", "as if greeting a friend"]:
        tokens = clause.split()
        assert unknown_verb(tokens, [False] * len(tokens), set()) is None, clause
    tokens = "perhaps she juggles".split()  # the verb after the adverb is still found
    assert unknown_verb(tokens, [False] * 3, set()) == 2


def test_open_verbs_in_a_place_s_words_are_read_from_the_parse():
    plan = _plan("She jumps at the bench. He sits on the bench. He stumbles to the ground.", WordMatcher())
    assert [(s.action, s.location) for s in plan.segments if s.kind == "action"] == [("jump", "bench")]
    # 'sit' and 'stumble' named as missing, each as a caption would say it
    assert any("'sit'" in w for w in plan.warnings) and any("'stumble'" in w for w in plan.warnings)
