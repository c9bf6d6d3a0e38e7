"""The scheduler: story + scene -> Plan. The one entry point the gateway and the app call."""

from __future__ import annotations

import hashlib
import logging
from collections import OrderedDict
from typing import TYPE_CHECKING, Any, Literal

from pydantic import ValidationError

from proto.v1.cast import CastPlan
from proto.v1.plan import GaitSpeed, Plan, Scene
from proto.v1.plan_input import PlanInput
from services.scheduler.domain.errors import EmptyStory, InvalidRequest, NoActions, SchedulerError, StoryTooLong
from services.scheduler.domain.language_model import LanguageModel, shared_language
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionLimits, standing_captions
from services.scheduler.domain.open_vocabulary import CaptionMatcher, caption_triggers, resolve_open_steps
from services.scheduler.domain.paths import SceneGraph
from services.scheduler.domain.reachability import unreachable_places, unused_warnings
from services.scheduler.domain.scene import load_scene
from services.scheduler.domain.speeds import SpeedTable
from services.scheduler.domain.story_reader import read_story
from services.scheduler.domain.timeline import Timeline
from services.scheduler.settings import SchedulerSettings

if TYPE_CHECKING:  # imported where the LLM backend needs it: a rules plan does not (CLI start)
    import httpx

log = logging.getLogger(__name__)
Backend = Literal["rules", "llm"]
# per scene: its path graph, its name index, and location index -> why nobody can reach it
SceneTools = tuple[SceneGraph, LocationIndex, dict[int, str]]


class Scheduler:
    """Turns stories into plans. Create once; it caches each scene's path graph (LRU).

    `http_client` (optional) is the httpx.Client used for the LLM backend; one is created
    lazily from the settings otherwise. `caption_matcher` (optional, open_vocabulary.py) compares
    a clause whose verb no rule knows with the vocabulary's captions by the sentence encoder.
    """

    def __init__(self, settings: SchedulerSettings | None = None,
                 http_client: httpx.Client | None = None, cache_size: int = 16,
                 caption_matcher: CaptionMatcher | None = None,
                 language: LanguageModel | None = None) -> None:
        self.settings = settings or SchedulerSettings()
        self.language = language or shared_language()  # spaCy, loaded on the first plan
        self._http = http_client
        self.caption_matcher = caption_matcher
        self._llm_dialects: dict[str, str] = {}  # LLM url -> the structured-output dialect it speaks
        self._graphs: OrderedDict[str, SceneTools] = OrderedDict()
        self._cache_size = cache_size

    def _scene_tools(self, scene: Scene) -> SceneTools:
        key = hashlib.sha1(scene.model_dump_json().encode()).hexdigest()
        hit = self._graphs.get(key)
        if hit is not None:
            self._graphs.move_to_end(key)
            return hit
        clearance = self.settings.scheduler_clearance_m
        graph = SceneGraph.build(scene, clearance)
        problems = unreachable_places(scene, graph.obstacles, clearance, graph.src_dist[0])
        tools = (graph, LocationIndex(scene), problems)
        self._graphs[key] = tools
        while len(self._graphs) > self._cache_size:
            self._graphs.popitem(last=False)
        return tools

    def check_story(self, story: object) -> str:
        if not isinstance(story, str):
            raise InvalidRequest("The story must be a string.", "story")
        if not story.strip():
            raise EmptyStory("The story is empty.", "story")
        limit = self.settings.scheduler_max_story_chars
        if len(story) > limit:
            raise StoryTooLong(
                f"The story has {len(story)} characters; the limit is {limit}.", "story")
        return story

    def plan(self, story: str, scene: Scene | dict[str, Any] | str, backend: Backend = "rules",
             vocabulary: list[str] | None = None,
             gait_speeds: list[GaitSpeed] | list[dict[str, Any]] | None = None) -> Plan:
        """Plan `story` in `scene` (a Scene, its dict or JSON text).

        backend 'rules' is the embedded parser; 'llm' asks the configured endpoint and falls
        back to 'rules' (with a warning in Plan.warnings) on failure, invalid output or timeout.
        `vocabulary`: the motion database's captions (retrieval's vocabulary): shown to the
        LLM, and their verbs read by the rules parser; with it, a clause whose verb no rule
        knows becomes an action matched to a caption, or a warning (open_vocabulary.py). `gait_speeds`: the motion
        database's measured speeds (PlanRequest.gait_speeds); None = the vocabulary's
        constants. Raises SchedulerError subclasses (each with `.field`) on bad input.
        """
        story = self.check_story(story)
        if backend not in ("rules", "llm"):
            raise InvalidRequest(f"Unknown backend '{backend}'; use 'rules' or 'llm'.", "backend")
        if vocabulary is not None and (
            not isinstance(vocabulary, list) or not all(isinstance(v, str) for v in vocabulary)
        ):
            raise InvalidRequest("vocabulary must be a list of strings.", "vocabulary")
        try:
            speeds = SpeedTable(gait_speeds)
        except (TypeError, ValidationError) as exc:
            raise InvalidRequest(f"gait_speeds: {exc}", "gait_speeds") from exc
        s = self.settings
        scene = load_scene(scene, s.scheduler_clearance_m)
        graph, index, unreachable = self._scene_tools(scene)
        warnings: list[str] = []
        used: Backend = "rules"
        steps = None
        fallback = None  # why the LLM gave no plan, when it was asked
        if backend == "llm":
            from services.scheduler.domain.llm import LLMFailure, llm_steps  # a rules plan never needs it

            try:
                reading = llm_steps(story, scene, s, self._client(), vocabulary, self._llm_dialects)
                steps, used = reading.steps, "llm"
                warnings += reading.warnings
            except LLMFailure as exc:
                log.warning("LLM backend failed, using rules: %s%s", exc, f" ({exc.detail})" if exc.detail else "")
                warnings.append(f"LLM backend unavailable ({exc}); used the embedded parser.")
                fallback = str(exc)
        if steps is None:
            triggers = caption_triggers(vocabulary) if vocabulary is not None else None
            try:
                parsed = read_story(story, index, self.language, MotionLimits(s.scheduler_max_step_s), triggers)
            except SchedulerError as exc:
                exc.fallback = fallback
                raise
            steps = parsed.steps
            warnings += parsed.warnings
        steps, open_warnings = resolve_open_steps(steps, vocabulary or [], self.caption_matcher,
                                                  s.scheduler_open_vocabulary_floor)
        warnings += open_warnings
        steps, stand_warnings = standing_captions(steps, vocabulary)
        warnings += stand_warnings
        if not steps:
            missing = " ".join(w for w in warnings if "left out" in w)
            refusal = NoActions(
                "The story describes no movement or action the scheduler can play"
                + (f": {missing} " if missing else " (e.g. 'walks to the bench', 'waves', 'bows', 'dances'). ")
                + "To add a motion, bring mocap of it into your own database (README: 'Bring your own "
                "mocap'); its captions then become actions.", "story")
            refusal.fallback = fallback
            raise refusal
        timeline = Timeline(scene, graph, s.scheduler_fps, s.scheduler_max_plan_s,
                            s.scheduler_max_segments, speeds, unreachable)
        segments = timeline.run(steps)
        if not segments:
            raise NoActions("The story produced no motion (every step was already done).", "story")
        warnings += unused_warnings(scene, unreachable, {n - 1 for n in timeline.history if n > 0})
        return Plan(
            scene=scene.name, fps=s.scheduler_fps, duration_s=segments[-1].end_s, backend=used,
            start_position=list(scene.start.position), start_facing=scene.start.facing,
            segments=segments, warnings=warnings + timeline.warnings + speeds.warnings,
        )

    def plan_input(self, plan: PlanInput, scene: Scene | dict[str, Any] | str, vocabulary: list[str] | None = None,
                   gait_speeds: list[GaitSpeed] | None = None) -> Plan:
        """A plan given segment by segment, timed in `scene` with this scheduler's path planner
        and limits (plan_input.plan_from_input)."""
        from services.scheduler.domain.plan_input import plan_from_input

        return plan_from_input(self, plan, scene, vocabulary, gait_speeds)

    def plan_story(self, story: str, scene: Scene | dict[str, Any] | str, backend: Backend = "rules",
                   vocabulary: list[str] | None = None,
                   gait_speeds: list[GaitSpeed] | list[dict[str, Any]] | None = None) -> Plan | CastPlan:
        """`plan()` for a story of one character (the same Plan, byte for byte); a CastPlan, one
        Plan per character on one clock, for a story of two or more (cast_planner.py). With the
        LLM backend the rules' cast analysis gives each clause to its character and the LLM plans
        each clause (llm_cast.py); a character it gives no plan is read by the rules, with a
        warning."""
        from services.scheduler.domain.cast_planner import find_cast, plan_cast
        from services.scheduler.domain.characters import may_have_cast

        story = self.check_story(story)
        if not may_have_cast(story):
            return self.plan(story, scene, backend, vocabulary, gait_speeds)
        s = self.settings
        loaded = load_scene(scene, s.scheduler_clearance_m)
        reading = find_cast(story, loaded, self.language)
        if len(reading.characters) < 2:
            return self.plan(story, loaded, backend, vocabulary, gait_speeds)
        if backend not in ("rules", "llm"):
            raise InvalidRequest(f"Unknown backend '{backend}'; use 'rules' or 'llm'.", "backend")
        try:
            speeds = SpeedTable(gait_speeds)
        except (TypeError, ValidationError) as exc:
            raise InvalidRequest(f"gait_speeds: {exc}", "gait_speeds") from exc
        triggers = caption_triggers(vocabulary) if vocabulary is not None else None
        reader = None
        if backend == "llm":
            from services.scheduler.domain.llm_cast import LLMClauseReader  # a rules plan never needs it

            reader = LLMClauseReader(loaded, s, self._client(), self.language, vocabulary, triggers,
                                     self._llm_dialects)
        cast = plan_cast(story, loaded, reading, s, self._scene_tools, speeds, self.language, triggers,
                         vocabulary, self.caption_matcher, reader=reader)
        return reader.mark(cast) if reader is not None else cast

    def _client(self) -> httpx.Client:
        if self._http is None:
            import httpx

            self._http = httpx.Client(timeout=self.settings.llm_timeout_s)
        return self._http

    def close(self) -> None:
        if self._http is not None:
            self._http.close()
