"""The grammar of motion read from the parse: speed words, "in place", "at the same time",
counter-clockwise and the verbs the small model tags as nouns, from the dependency structure;
two motions at the same time layered or said to be played one after the other; a motion noun
("a handstand") matched by its word, never by the sub-word the encoder hears in it."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.scheduler.domain import Scheduler, SchedulerError
from services.scheduler.domain import verb_phrases as vp

DOMAIN = Path(__file__).resolve().parents[2] / "services" / "scheduler" / "domain"
OPEN = {"name": "open", "bounds": {"min": [-20, -20], "max": [20, 20]}, "start": {"position": [0, 0], "facing": 0},
        "locations": [{"name": "post", "position": [0, 15]}]}


@pytest.fixture(scope="module")
def language():
    from services.scheduler.domain.language_model import LanguageModel

    return LanguageModel()


def _verb(language, text: str, word: str) -> vp.VerbPhrase:
    from services.scheduler.domain.parsed_text import prepare

    sent = next(iter(prepare(text, language.parse).doc.sents))
    phrases = vp.verb_phrases(sent, set())
    return next(p for p in phrases if p.token.lower_ == word)


@pytest.mark.parametrize(("text", "factor"), [
    ("a person walks very slowly forward", 0.55), ("a person walks slowly forward", 0.7),
    ("a person walks forward at a normal pace", 1.0), ("a person walks briskly forward", 1.25),
    ("a person walks forward in a hurry", 1.3), ("a person walks forward", 1.0)])
def test_speed_words_are_read_from_the_verbs_dependents(language, text, factor):
    assert vp.speed_factor(_verb(language, text, "walks")) == pytest.approx(factor)


def test_in_place_and_counter_clockwise_come_from_the_parse(language):
    assert vp.in_place(_verb(language, "a person jogs in place", "jogs"))
    assert vp.in_place(_verb(language, "a person turns around on the spot", "turns"))
    assert not vp.in_place(_verb(language, "a person walks to a place", "walks"))
    for text in ("a person walks in a circle counter-clockwise", "a person walks in a circle anti clockwise",
                 "a person walks in a circle counterclockwise"):
        assert vp.counter_clockwise(_verb(language, text, "walks").own), text
    assert not vp.counter_clockwise(_verb(language, "a person walks in a circle clockwise", "walks").own)


def test_a_gesture_after_simultaneously_is_layered_on_the_walk():
    # the small model reads 'waves' here as the walk's object: the wave was dropped
    for text in ("a person walks forward and simultaneously waves", "a person simultaneously walks forward and waves",
                 "a person walks forward and waves at the same time"):
        plan = Scheduler().plan(text, OPEN)
        (seg,) = plan.segments
        assert seg.kind == "locomotion" and seg.layer is not None and seg.layer.action.startswith("wave"), text
        assert plan.warnings == [], text


def test_what_cannot_be_layered_is_played_in_turn_and_said():
    plan = Scheduler().plan("a person turns left and simultaneously raises his right hand", OPEN)
    assert [s.action for s in plan.segments][-1] == "raise-up-right-hand"
    assert all(s.layer is None for s in plan.segments)
    assert any("at the same time" in w and "one after the other" in w for w in plan.warnings)


@pytest.fixture(scope="module")
def encoder_scheduler():
    from services.scheduler.domain.open_vocabulary import lazy_encoder_matcher as caption_matcher

    return Scheduler(caption_matcher=caption_matcher())


CAPTIONS = ["raise both hands", "raise the left hand", "raise the right hand", "bow", "wave the right hand",
            "do some swordplay"]


def test_a_motion_noun_is_named_missing_not_matched_by_a_sub_word(encoder_scheduler):
    # the encoder puts 'do a handstand' 0.59 from 'raise both hands' (by 'hand'), above the floor
    with pytest.raises(SchedulerError) as err:
        encoder_scheduler.plan("a person does a handstand", OPEN, vocabulary=CAPTIONS)
    assert "handstand" in err.value.message and "raise both hands" in err.value.message
    plan = encoder_scheduler.plan("a person bows and then does a handstand", OPEN, vocabulary=CAPTIONS)
    assert [s.action for s in plan.segments] == ["bow"]
    assert any("handstand" in w and "nearest" in w for w in plan.warnings)
    # a caption that names the noun is its match
    plan = encoder_scheduler.plan("a person does some swordplay", OPEN, vocabulary=CAPTIONS)
    assert [s.text for s in plan.segments] == ["do some swordplay"] and plan.warnings == []


def test_the_readers_of_the_parse_match_no_raw_text():
    """The grammar readers work on the Doc: no regular expressions over the text in them."""
    for module in ("motion_language.py", "verb_phrases.py", "layering.py"):
        source = (DOMAIN / module).read_text()
        assert "import re\n" not in source and "re.compile" not in source, module
