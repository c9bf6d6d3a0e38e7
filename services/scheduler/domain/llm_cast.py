"""The LLM backend for a story with several characters.

The rules' cast analysis (characters.py) finds the characters, resolves pronouns and "the
other", and gives each clause to its subject, with the other characters taken out of its text
("Anna waves at Ben" -> "Anna waves" and a 'face' tie); the LLM then plans each clause as a
story about one character, the prompt and the answer schema of llm.py. Its steps keep the
clause they came from by construction, so the cast planner times and ties them as it does the
rules' (cast_planner.py).

Why not one answer with a track per character: the answer would have to carry the subject of
every step, so the model would do the coreference ("she", "the other", "both") as well as the
motion; SmolLM2-135M, the model `make llm` serves, already gets one character's steps wrong
half the time, and its quotes, which would be the only link back to the clauses, are rarely the
story's words. The cast analysis is deterministic and measured (`storymotion eval characters`);
a clause is short, so each request is small (the fixed part of the prompt is the same for all,
which llama.cpp's server keeps between requests).

A character's clauses are all the LLM's or all the rules': when a clause gets no usable answer,
that character is read by the rules, with a warning naming it; when the server itself fails
(no URL, refused, timed out, unreachable), the characters not yet read are read by the rules
too, without asking again.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from proto.v1.plan import Scene
from services.scheduler.domain.llm import LLMFailure, llm_steps
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionLimits
from services.scheduler.domain.steps import Step
from services.scheduler.domain.story_reader import read_story
from services.scheduler.settings import SchedulerSettings

if TYPE_CHECKING:
    import httpx

    from proto.v1.cast import CastPlan
    from services.scheduler.domain.language_model import LanguageModel

log = logging.getLogger("storymotion.scheduler.llm")


@dataclass
class LLMClauseReader:
    """cast_planner.ClauseReader by the LLM, one request per clause; the rules for a character
    the LLM gives no plan."""

    scene: Scene
    settings: SchedulerSettings
    client: httpx.Client
    language: LanguageModel
    vocabulary: list[str] | None
    triggers: dict[str, str] | None
    dialects: dict[str, str]
    fell_back: set[str] = field(default_factory=set)  # characters the rules read (no usable answer)
    failed: str | None = None  # why the server gave no answer (then nobody more is asked)
    requests: int = 0  # clauses sent

    def __call__(self, name: str, text: str, pieces: list[tuple[int, str]]) -> tuple[list[Step], list[str]]:
        if self.failed is None:
            try:
                return self._by_llm(pieces)
            except LLMFailure as exc:
                log.warning("LLM backend failed for %s, using rules: %s%s", name, exc,
                            f" ({exc.detail})" if exc.detail else "")
                why = str(exc)
                if not exc.of_story:
                    self.failed = why
        else:
            why = self.failed
        self.fell_back.add(name)
        parsed = read_story(text, LocationIndex(self.scene), self.language,
                            MotionLimits(self.settings.scheduler_max_step_s), self.triggers)
        return parsed.steps, [f"LLM backend unavailable ({why}); the embedded parser read this character."] \
            + parsed.warnings

    def _by_llm(self, pieces: list[tuple[int, str]]) -> tuple[list[Step], list[str]]:
        """Each clause's steps, spans moved into the joined text (the clause's whole words where
        the model's quote is not found in it), and the answers' warnings."""
        out: list[Step] = []
        warnings: list[str] = []
        for lo, clause in pieces:
            self.requests += 1
            reading = llm_steps(clause, self.scene, self.settings, self.client, self.vocabulary, self.dialects)
            warnings += reading.warnings
            for st in reading.steps:
                span = (lo, lo + len(clause)) if st.span is None else (lo + st.span[0], lo + st.span[1])
                layer = None if st.layer is None else replace(st.layer, span=span)
                out.append(replace(st, span=span, layer=layer))
        return out, warnings

    def mark(self, cast: CastPlan) -> CastPlan:
        """Each character's plan says which parser read it; the cast is the LLM's when every
        character's is. A character with no clause of its own to read (only "follows her") fell
        back to nothing: its plan is the cast's ties, and the LLM's."""
        for member in cast.characters:
            member.plan.backend = "rules" if member.name in self.fell_back else "llm"
        cast.backend = "llm" if all(m.plan.backend == "llm" for m in cast.characters) else "rules"
        return cast
