"""The language benchmark (`storymotion eval language`): prompts written the way
text-to-motion evaluation sets and user studies write them, each planned by the scheduler and
checked against its expectations (evaluation.language_checks).

Prompts: bench/language/prompts.yaml, grouped by category. Splits are fixed by position: in
each category, in file order, prompts 0, 3, 6, ... are the validation split (tune on them),
the rest the frozen test split (report; never tune on them, never edit them).
tests/evaluation/test_language_bench.py pins the test split's SHA-256 (`split_digest`), so a
change to it is noticed. A prompt added later says `split: validation` and is left out of the
positions (so it goes to neither split's position count, and the frozen split stays as it was);
only validation prompts are added that way: a new test prompt would be one seen while tuning.

A prompt without `scene` is planned in the open floor (proto.v1.open_floor); a prose story
names its scene (examples/scenes/<scene>.json). Plans are made as `storymotion plan` makes
them: the embedded Scheduler with the sentence-encoder caption matcher, the motion database's
measured gait speeds and its captions as the vocabulary.

With the LLM backend, the server's answers can be kept on disk (evaluation.llm_answers, `--llm-cache`):
a run that stops is resumed without asking again, two processes against two servers share the
answers (one planning the prompts from the end), and `--cached-only` scores the prompts whose
answers are all on disk, naming the others as not run.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from evaluation.language_checks import Refusal, check, unknown_keys
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Plan, Scene

if TYPE_CHECKING:
    import httpx

    from evaluation.llm_answers import AnswerCache
    from services.scheduler.domain import Scheduler

log = logging.getLogger("storymotion.eval.language")

REPO = Path(__file__).resolve().parent.parent
PROMPTS = REPO / "bench" / "language" / "prompts.yaml"
SCENES = REPO / "examples" / "scenes"
SPLITS = ("validation", "test", "all")
VALIDATION_EVERY = 3  # in each category, every third prompt (from the first) is validation
QUICK_PER_CATEGORY = 1  # --quick: the first validation prompt of each category


@dataclass(frozen=True)
class Prompt:
    id: str
    category: str
    split: str
    text: str
    scene: str | None
    expect: dict[str, Any] = field(default_factory=dict)

    def canonical(self) -> str:
        """The prompt as canonical JSON (what the frozen split's digest covers)."""
        return json.dumps({"id": self.id, "category": self.category, "text": self.text, "scene": self.scene,
                           "expect": self.expect}, sort_keys=True, separators=(",", ":"))


def load_prompts(split: str = "all", path: Path = PROMPTS) -> list[Prompt]:
    """The prompts of `split` ('validation', 'test' or 'all'), in file order."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, not {split!r}")
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    out: list[Prompt] = []
    seen: set[str] = set()
    for category, rows in doc["categories"].items():
        i = 0  # position among the prompts the split is read from
        for row in rows:
            if row["id"] in seen:
                raise ValueError(f"{path}: prompt id {row['id']!r} twice")
            seen.add(row["id"])
            if bad := unknown_keys(row.get("expect") or {}):
                raise ValueError(f"{path}: prompt {row['id']!r}: unknown expectation keys {bad}")
            if (stated := row.get("split")) is not None:
                if stated != "validation":
                    raise ValueError(f"{path}: prompt {row['id']!r}: split may only be stated as 'validation'")
                which = "validation"
            else:
                which = "validation" if i % VALIDATION_EVERY == 0 else "test"
                i += 1
            out.append(Prompt(row["id"], category, which, row["text"], row.get("scene"), dict(row.get("expect") or {})))
    return [p for p in out if split == "all" or p.split == split]


def split_digest(prompts: list[Prompt]) -> str:
    """SHA-256 of the prompts' canonical JSON, one per line, in order."""
    return hashlib.sha256("\n".join(p.canonical() for p in prompts).encode()).hexdigest()


def quick_prompts() -> list[Prompt]:
    """A few prompts for `make test`: the first validation prompt of each category."""
    out: list[Prompt] = []
    per: dict[str, int] = {}
    for p in load_prompts("validation"):
        if per.get(p.category, 0) < QUICK_PER_CATEGORY:
            per[p.category] = per.get(p.category, 0) + 1
            out.append(p)
    return out


class LanguagePlanner:
    """Plans prompts as `storymotion plan` does: one Scheduler (caption matcher, the database's
    gait speeds and captions), scenes read once."""

    def __init__(self, db_dir: Path | None = None, http_client: httpx.Client | None = None) -> None:
        from motiondb.database import open_database
        from motiondb.settings import DatabaseSettings
        from services.scheduler.domain import Scheduler
        from services.scheduler.domain.open_vocabulary import lazy_encoder_matcher

        db = open_database(db_dir or DatabaseSettings().db_dir)
        self.gait_speeds = list(db.gait_speeds["rows"])
        self.vocabulary = sorted({c for clip in db.clips for c in clip.captions})
        self.scheduler: Scheduler = Scheduler(caption_matcher=lazy_encoder_matcher(), http_client=http_client)
        self._scenes: dict[str | None, Scene] = {None: open_floor_scene()}

    def scene(self, name: str | None) -> Scene:
        if name not in self._scenes:
            self._scenes[name] = Scene.model_validate_json((SCENES / f"{name}.json").read_text())
        return self._scenes[name]

    def plan(self, text: str, scene: str | None, backend: str = "rules") -> Plan | Refusal:
        from services.scheduler.domain import SchedulerError

        try:
            return self.scheduler.plan(text, self.scene(scene), backend=backend,  # type: ignore[arg-type]
                                       gait_speeds=self.gait_speeds, vocabulary=self.vocabulary)
        except SchedulerError as exc:
            return Refusal(exc.type, exc.field, exc.message, exc.fallback)


def score(prompts: list[Prompt], planner: LanguagePlanner, backend: str = "rules",
          answers: AnswerCache | None = None, from_end: bool = False) -> dict[str, Any]:
    """{"prompts", "right", "right_share", "by_category", "failures"} over `prompts`; with
    backend 'llm', "fallbacks" counts the plans the scheduler made with the rules instead (the
    LLM failed, timed out or answered invalidly: Plan.backend says so) and the rules' refusals
    after such a failure (Refusal.fallback), and "fallback_reasons" the scheduler's warnings
    about it (first 120 characters) with their counts. A fallback is not the backend's work: it
    is never counted right ("right_with_fallbacks" counts it as the checks find it). "segments" counts
    the segments of the plans made by `backend` itself, those that carry a `story_span` and
    those with an upper-body `layer` (what each backend tells of where a segment came from).
    `answers` (offline): a prompt whose LLM answer is not on disk is left out ("not_run").
    `from_end`: planned last to first (the score is the same)."""
    by: dict[str, dict[str, Any]] = {}
    not_run: list[str] = []
    failures = []
    right = 0
    used_backends: set[str] = set()
    fallbacks = 0
    fallbacks_right = 0
    reasons: Counter[str] = Counter()
    own = {"segments": 0, "with_story_span": 0, "layered": 0}
    for k, p in enumerate(reversed(prompts) if from_end else prompts):
        log.info("prompt %d/%d %s (%s)", k + 1, len(prompts), p.id, backend)
        missed = answers.missed if answers is not None else 0
        outcome = planner.plan(p.text, p.scene, backend)
        if answers is not None and answers.missed > missed:
            not_run.append(p.id)
            continue
        fell_back = False
        if isinstance(outcome, Plan):
            used_backends.add(outcome.backend)
            if outcome.backend != backend:
                fell_back = True
                reasons.update(w[:120] for w in outcome.warnings if w.startswith("LLM backend"))
            else:
                own["segments"] += len(outcome.segments)
                own["with_story_span"] += sum(s.story_span is not None for s in outcome.segments)
                own["layered"] += sum(s.layer is not None for s in outcome.segments)
        elif outcome.fallback is not None and backend != "rules":
            fell_back = True
            reasons.update([f"LLM backend unavailable ({outcome.fallback}); the rules refused"[:120]])
        why = check(p.expect, outcome)
        if fell_back:
            fallbacks += 1
            fallbacks_right += not why
            why = [f"the rules' {'plan' if isinstance(outcome, Plan) else 'refusal'}, not the {backend}'s"
                   + (f" (the checks: {'; '.join(why)})" if why else " (the checks pass)")]
        row = by.setdefault(p.category, {"prompts": 0, "right": 0})
        row["prompts"] += 1
        if why:
            failures.append({"id": p.id, "category": p.category, "text": p.text, "why": why})
        else:
            row["right"] += 1
            right += 1
    for row in by.values():
        row["right_share"] = round(row["right"] / row["prompts"], 4)
    scored = len(prompts) - len(not_run)
    out = {
        "prompts": scored, "right": right, "right_share": round(right / scored, 4) if scored else 0.0,
        "by_category": by, "plan_backends": sorted(used_backends), "fallbacks": fallbacks,
        "right_with_fallbacks": right + fallbacks_right,
        "fallback_reasons": dict(reasons.most_common()), "segments": own, "failures": failures,
    }
    if answers is not None:
        out |= {"of_prompts": len(prompts), "not_run": [p.id for p in prompts if p.id in set(not_run)]}
    return out


def plan_seconds_per_1000_words(planner: LanguagePlanner, repeats: int = 5) -> float:
    """Median warm wall time of planning the scheduler benchmark's 1,000-word park story, s
    (the same story `storymotion bench scheduler` times), per 1,000 words."""
    import statistics

    from bench.bench_scheduler import make_story

    story = make_story(1000)
    scene = planner.scene("park")
    planner.plan(story, "park")  # warm: the scene graph and the encoder
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        planner.scheduler.plan(story, scene, gait_speeds=planner.gait_speeds, vocabulary=planner.vocabulary)
        times.append(time.perf_counter() - t)
    return round(statistics.median(times) * 1000 / len(story.split()), 4)


def cli_plan_seconds(runs: int = 3) -> dict[str, Any]:
    """Median wall seconds of `storymotion plan` of one sentence in a fresh process (the
    interpreter start, imports, the database and the sentence encoder included), and its median
    CPU seconds (user + system, from wait4: on shared cores the CPU time says better than the
    wall what an idle machine would take)."""
    import os
    import statistics
    import subprocess
    import sys
    import tempfile

    sentence = "A person walks forward and waves.\n"
    exe = Path(sys.executable).with_name("storymotion")
    with tempfile.TemporaryDirectory() as tmp:
        story = Path(tmp) / "one.txt"
        story.write_text(sentence)
        cmd = [str(exe), "plan", str(story), "--scene", str(SCENES / "park.json"), "--json"]
        walls, cpus = [], []
        for _ in range(runs):
            t = time.perf_counter()
            with (Path(tmp) / "stderr").open("w+") as err:  # a file: a pipe could fill and block
                proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=dict(os.environ))
                _, status, usage = os.wait4(proc.pid, 0)
                walls.append(time.perf_counter() - t)
                cpus.append(usage.ru_utime + usage.ru_stime)
                if os.waitstatus_to_exitcode(status) != 0:
                    err.seek(0)
                    raise RuntimeError(f"{' '.join(cmd)} failed: {err.read()[-500:]}")
    shown = f"storymotion plan one-sentence.txt --scene examples/scenes/park.json --json  # {sentence.strip()!r}"
    return {"command": shown, "wall_median_s": round(statistics.median(walls), 3),
            "cpu_median_s": round(statistics.median(cpus), 3), "runs": runs}


def run_language(split: str = "validation", backend: str = "rules", quick: bool = False, timing: bool = False,
                 planner: LanguagePlanner | None = None, llm_cache: Path | None = None, cached_only: bool = False,
                 from_end: bool = False, frames: bool = False) -> dict[str, Any]:
    """The benchmark's JSON: the score of the split (quick: a few validation prompts) and,
    with `timing`, the warm plan time per 1,000 words and the CLI plan of one sentence.
    `frames`: also "frames", the prompts generated through the production pipeline (planned by
    `backend` there too) and checked on their output frames (evaluation.language_frames).
    `llm_cache` (backend llm): the directory of the server's answers (evaluation.llm_answers);
    `cached_only`: no request sent, the prompts without an answer there named as not run."""
    prompts = quick_prompts() if quick else load_prompts(split)
    answers = None
    if backend == "llm" and llm_cache is not None and planner is None:
        import httpx

        from evaluation.llm_answers import AnswerCache
        from services.scheduler.settings import SchedulerSettings

        answers = AnswerCache(llm_cache, offline=cached_only)
        planner = LanguagePlanner(http_client=httpx.Client(transport=answers,
                                                           timeout=SchedulerSettings().llm_timeout_s))
    elif cached_only:
        raise ValueError("cached_only needs the llm backend and an llm_cache directory")
    planner = planner or LanguagePlanner()
    started = time.perf_counter()
    result: dict[str, Any] = {"bench": "language", "split": "quick" if quick else split, "backend": backend}
    result |= score(prompts, planner, backend, answers if cached_only else None, from_end)
    if answers is not None:
        result["llm_cache"] = answers.summary()
    result["wall_s"] = round(time.perf_counter() - started, 2)
    if not quick:
        result["test_split_sha256"] = split_digest(load_prompts("test"))
    if frames:
        from evaluation.language_frames import FrameLevel

        started = time.perf_counter()
        frame_level = FrameLevel().score(prompts, backend=backend)
        result["frames"] = frame_level | {"wall_s": round(time.perf_counter() - started, 2)}
    if timing:
        import os

        result["timing"] = {
            "load_1min_before": round(os.getloadavg()[0], 2),
            "plan_s_per_1000_words": plan_seconds_per_1000_words(planner), "plan_target_s": 0.5,
            "cli_plan_one_sentence": cli_plan_seconds(runs=5) | {"target_s": 2.0},
        }
    return result


__all__ = ["LanguagePlanner", "Prompt", "SPLITS", "load_prompts", "quick_prompts", "run_language", "score",
           "split_digest"]
