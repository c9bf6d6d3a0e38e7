"""What a plan shows its user quotes the story's words: the parse reads each scene place name as
one placeholder noun (parsed_text.PLACE_NOUN), and no warning, error, source or segment text may
show that noun where the story says a place."""

from __future__ import annotations

import json
import random
import re

import pytest

from evaluation.language import load_prompts
from evaluation.stories import load_scene
from proto.v1.open_floor import open_floor_scene
from services.scheduler.domain import Scheduler, SchedulerError
from services.scheduler.domain.parsed_text import PLACE_NOUN
from tests.scheduler.conftest import REPO
from tests.scheduler.test_fuzz import PARK, WORDS, _grammar_story
from tests.scheduler.test_open_vocabulary import CAPTIONS, WordMatcher

_PLACEHOLDER = re.compile(rf"\b{PLACE_NOUN}\b", re.IGNORECASE)
MANIFESTS = [REPO / "bench" / "stories" / "manifest.json", REPO / "bench" / "stories" / "wide.json"]


def _stories() -> list[tuple[str, dict]]:
    """(text, scene) of the validation prompts, the 54 benchmark stories and test_fuzz's seeded stories."""
    floor = open_floor_scene().model_dump(mode="json")
    out = [(p.text, load_scene(p.scene) if p.scene else floor) for p in load_prompts("validation")]
    for manifest in MANIFESTS:
        out += [(s["text"], load_scene(s["scene"])) for s in json.loads(manifest.read_text())["stories"]]
    well_formed, salad = random.Random(0), random.Random(1)
    out += [(_grammar_story(well_formed), PARK) for _ in range(100)]
    out += [(" ".join(salad.choice(WORDS) for _ in range(salad.randint(1, 40))), PARK) for _ in range(200)]
    return out


def _shown(scheduler: Scheduler, text: str, scene: dict, vocabulary: list[str] | None) -> list[str]:
    """Every text of the plan (or the error) that a user reads."""
    try:
        plan = scheduler.plan(text, scene, vocabulary=vocabulary)
    except SchedulerError as exc:
        return [exc.message]
    shown = list(plan.warnings)
    for seg in plan.segments:
        shown += [seg.text, seg.source or ""]
        if seg.layer is not None:
            shown += [seg.layer.text, seg.layer.source or ""]
    return shown


# without captions; with captions and no encoder; with captions and a matcher (their warnings differ)
BACKENDS = {"no captions": (None, None), "captions": (CAPTIONS, None), "matcher": (CAPTIONS, WordMatcher)}


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_no_warning_error_or_source_shows_the_place_placeholder(backend):
    vocabulary, matcher = BACKENDS[backend]
    scheduler = Scheduler(caption_matcher=matcher() if matcher else None)
    stories = _stories()
    prompts = len(load_prompts("validation"))
    assert prompts >= 220 and len(stories) == prompts + 54 + 300  # every set was read
    leaks = [(text, s) for text, scene in stories if not _PLACEHOLDER.search(text)
             for s in _shown(scheduler, text, scene, vocabulary) if _PLACEHOLDER.search(s)]
    assert leaks == []


def test_an_open_phrase_says_the_place_as_the_story_does():
    story = "past both dashes left punches angrily pond dances ? 0 goes"
    with pytest.raises(SchedulerError) as caught:
        Scheduler().plan(story, PARK, vocabulary=CAPTIONS)
    assert "no action known for 'leave punches angrily pond dances'" in caught.value.message
