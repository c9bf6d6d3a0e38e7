"""The several-characters benchmark (`storymotion eval characters`): stories with two
to four characters (bench/characters/stories.yaml), planned by the scheduler
(Scheduler.plan_story) and scored at plan level: which character does which verb, meetings
(both walks end within MEET_TOLERANCE_S), follows and faces recorded, the closest two hips come
at any plan frame; and that stories of one character plan exactly as before (the Plan of
`Scheduler.plan`, byte for byte, or the same error, over the scheduler's story set, the story
benchmark, the examples and the language benchmark's prompts).

`score_story(story, result, frames=None)` scores one plan; `frames` (optional) are the
generated hips of each character, name -> (T, 2) ground positions (x, z) in metres at the
plan's fps, scored for separation the same way (frame-level metrics of the generator add to
this). `run_characters(split, quick, frames_for=None)` runs a split; `frames_for(story, cast)`
(optional) generates the frames of a CastPlan.

Plans use the scheduler's built-in gait speeds and words (no motion database): the scores are
about reading and timing, the same on every machine.
"""

from __future__ import annotations

import hashlib
import json
import re
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from proto.v1.cast import MIN_HIP_SEPARATION_M, CastPlan, Interaction
from proto.v1.plan import Plan, Scene, Segment

if TYPE_CHECKING:
    from services.scheduler.domain import Scheduler

REPO = Path(__file__).resolve().parent.parent
STORIES = REPO / "bench" / "characters" / "stories.yaml"
SCENES = REPO / "examples" / "scenes"
SPLITS = ("validation", "test", "all")
MEET_TOLERANCE_S = 0.5
QUICK_STORIES = 3  # --quick: the first validation stories, and a few single-character ones
# the frozen test split (split_digest of load_stories("test")): a change to it is noticed
FROZEN_TEST_SHA256 = "03edaaa650fbd64d3964df4cb5b12b7f8bdee6f87eb11de9d14ccdbd8eadff72"

Frames = dict[str, np.ndarray]


@dataclass(frozen=True)
class CastStory:
    id: str
    split: str
    scene: str
    text: str
    characters: list[str]
    verbs: list[dict[str, Any]] = field(default_factory=list)
    meets: list[list[str]] = field(default_factory=list)
    follows: list[list[str]] = field(default_factory=list)
    faces: list[list[str]] = field(default_factory=list)

    def canonical(self) -> str:
        return json.dumps({"id": self.id, "split": self.split, "scene": self.scene, "text": self.text,
                           "characters": self.characters, "verbs": self.verbs, "meets": self.meets,
                           "follows": self.follows, "faces": self.faces}, sort_keys=True, separators=(",", ":"))


def load_stories(split: str = "all", path: Path = STORIES) -> list[CastStory]:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, not {split!r}")
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    out = []
    for row in doc["stories"]:
        if row["split"] not in ("validation", "test"):
            raise ValueError(f"{path}: story {row['id']!r}: split must be validation or test")
        out.append(CastStory(row["id"], row["split"], row["scene"], row["text"], list(row["characters"]),
                             list(row.get("verbs") or []), list(row.get("meets") or []),
                             list(row.get("follows") or []), list(row.get("faces") or [])))
    return [s for s in out if split == "all" or s.split == split]


def split_digest(stories: list[CastStory]) -> str:
    return hashlib.sha256("\n".join(s.canonical() for s in stories).encode()).hexdigest()


def scene_of(name: str) -> Scene:
    return Scene.model_validate_json((SCENES / f"{name}.json").read_text())


def tracks(result: Plan | CastPlan) -> dict[str, Plan]:
    """name -> plan; a single Plan is one unnamed track."""
    if isinstance(result, CastPlan):
        return {m.name: m.plan for m in result.characters}
    return {"": result}


def _matches(seg: Segment, want: dict[str, Any]) -> bool:
    if seg.duration_source == "fill":
        return False
    action = want.get("action")
    if action is not None:
        names = action if isinstance(action, list) else [action]
        if not any(seg.action == a or re.fullmatch(str(a), seg.action) for a in names):
            return False
    place = want.get("location")
    return place is None or seg.location == place


def hip_separation(positions: Frames) -> tuple[float, int]:
    """(closest ground distance of two characters' hips over the frames, metres; frames where
    some pair is closer than MIN_HIP_SEPARATION_M). positions: name -> (T, 2)."""
    names = list(positions)
    best, below = float("inf"), np.zeros(0, dtype=bool)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            n = min(len(positions[a]), len(positions[b]))
            d = np.hypot(*(np.asarray(positions[a][:n]) - np.asarray(positions[b][:n])).T)
            if n:
                best = min(best, float(d.min()))
                close = d < MIN_HIP_SEPARATION_M
                below = close if len(below) == 0 else np.logical_or(below[:n], close[: len(below)])
    return best, int(below.sum())


def plan_positions(plans: dict[str, Plan]) -> Frames:
    """name -> (F + 1, 2): each plan's S(t) at every frame of the longest (the one plan sampler)."""
    from services.scheduler.domain.cast_spacing import positions

    names, pos = positions(plans)
    return {n: pos[i] for i, n in enumerate(names)}


def score_story(story: CastStory, result: Plan | CastPlan, frames: Frames | None = None,
                fell_back: frozenset[str] = frozenset()) -> dict[str, Any]:
    """One story's plan-level scores (and frame-level separation when `frames` are given).
    `fell_back`: characters the asked-for backend gave no plan (the rules read them instead):
    their right verbs are counted apart, in `verbs_right_by_fallback`, not in `verbs_right`."""
    plans = tracks(result)
    cast = list(plans)
    why: list[str] = []
    right = wrong_character = by_fallback = 0
    for want in story.verbs:
        who = want["who"]
        mine = plans.get(who)
        if mine is not None and any(_matches(s, want) for s in mine.segments):
            if who in fell_back:
                by_fallback += 1
                why.append(f"{who}: {want} right, but read by the rules (a fallback)")
            else:
                right += 1
            continue
        thieves = [n for n, p in plans.items() if n != who and any(_matches(s, want) for s in p.segments)]
        wrong_character += bool(thieves)
        why.append(f"{who}: no {want}" + (f" (given to {', '.join(thieves)})" if thieves else ""))
    inter = result.interactions if isinstance(result, CastPlan) else []

    def find(kind: str, a: str, b: str) -> Interaction | None:
        return next((i for i in inter if i.kind == kind and (i.character, i.other) == (a, b)), None)

    meet_diffs = []
    meets_found = 0
    met: list[Interaction] = []  # a pair's meetings are matched in story order, each once
    for a, b, place in story.meets:
        i = next((x for x in inter if x.kind == "meet" and {x.character, x.other} == {a, b}
                  and not any(x is y for y in met)), None)
        if i is not None:
            met.append(i)
        if i is None or i.place != place or i.other_segment is None:
            why.append(f"no meet of {a} and {b} at {place}")
            continue
        meets_found += 1
        end_a = plans[i.character].segments[i.segment].end_s
        end_b = plans[i.other].segments[i.other_segment].end_s
        meet_diffs.append(abs(end_a - end_b))
        if abs(end_a - end_b) > MEET_TOLERANCE_S:
            why.append(f"{a} and {b} arrive {abs(end_a - end_b):.2f} s apart")
    follows_found = sum(find("follow", f, lead) is not None for f, lead in story.follows)
    faces_found = sum(find("face", w, o) is not None or find("walk_to", w, o) is not None for w, o in story.faces)
    if follows_found < len(story.follows):
        why.append(f"follows: {follows_found}/{len(story.follows)} found")
    if faces_found < len(story.faces):
        why.append(f"faces: {faces_found}/{len(story.faces)} found")
    cast_right = cast == story.characters
    if not cast_right:
        why.append(f"cast {cast}, expected {story.characters}")
    sep, below = hip_separation(plan_positions(plans)) if len(plans) > 1 else (float("inf"), 0)
    out: dict[str, Any] = {
        "id": story.id, "characters": len(plans), "cast_right": cast_right, "verbs": len(story.verbs),
        "verbs_right": right, "verbs_right_by_fallback": by_fallback, "verbs_wrong_character": wrong_character,
        "meets": len(story.meets),
        "meets_found": meets_found, "meet_arrival_diff_s": [round(d, 4) for d in meet_diffs],
        "follows": len(story.follows), "follows_found": follows_found, "faces": len(story.faces),
        "faces_found": faces_found, "min_plan_hip_separation_m": round(sep, 4),
        "plan_frames_below_min": below, "why": why,
    }
    if frames is not None:
        fsep, fbelow = hip_separation(frames)
        out |= {"min_frame_hip_separation_m": round(fsep, 4), "frames_below_min": fbelow}
    return out


def single_character_stories(quick: bool) -> list[tuple[str, str, Scene]]:
    """(id, story, scene) of the one-character stories the scheduler already plans: its story
    set (tests/scheduler/data/stories.json), the story benchmark and the examples."""
    out = []
    data = json.loads((REPO / "tests" / "scheduler" / "data" / "stories.json").read_text())
    rows = data["stories"] if isinstance(data, dict) else data
    for row in rows:
        out.append((f"scheduler:{row['id']}", row["story"], scene_of(row["scene"])))
    manifest = json.loads((REPO / "bench" / "stories" / "manifest.json").read_text())
    for row in manifest["stories"]:
        out.append((f"stories:{row['id']}", row["text"], scene_of(row["scene"])))
    for path in sorted((REPO / "examples" / "stories").glob("*.txt")):
        name = path.stem.split("-")[0]
        if (SCENES / f"{name}.json").is_file():
            out.append((f"examples:{path.stem}", path.read_text(), scene_of(name)))
    from evaluation.language import load_prompts
    from proto.v1.open_floor import open_floor_scene

    for p in load_prompts("all"):  # the language benchmark's prompts, bad input included
        out.append((f"language:{p.id}", p.text, scene_of(p.scene) if p.scene else open_floor_scene()))
    return out[:QUICK_STORIES] if quick else out


def _outcome(plan: Callable[[str, Scene], Plan | CastPlan], text: str, scene: Scene) -> str:
    """The plan's JSON, or the error it raises (a refusal must stay the same refusal)."""
    from services.scheduler.domain import SchedulerError

    try:
        return plan(text, scene).model_dump_json()
    except SchedulerError as exc:
        return json.dumps(exc.envelope())


def unchanged_single(scheduler: Scheduler, quick: bool) -> dict[str, Any]:
    """How many one-character stories `plan_story` plans byte for byte as `plan` does."""
    changed = []
    stories = single_character_stories(quick)
    for sid, text, scene in stories:
        a, b = _outcome(scheduler.plan_story, text, scene), _outcome(scheduler.plan, text, scene)
        if a != b:
            changed.append(sid)
    return {"stories": len(stories), "unchanged": len(stories) - len(changed), "changed": changed}


def run_characters(split: str = "validation", quick: bool = False,
                   frames_for: Callable[[CastStory, Plan | CastPlan], Frames] | None = None,
                   scheduler: Scheduler | None = None, path: Path = STORIES, backend: str = "rules",
                   llm_cache: Path | None = None) -> dict[str, Any]:
    """The split's scores; `quick`: the first QUICK_STORIES validation stories; `path`: another
    story file of the same format (bench/characters/stress.yaml); `backend` 'llm': each
    character's clauses planned by the LLM (STORYMOTION_LLM_URL), its answers kept in
    `llm_cache` (evaluation.llm_answers). One-character stories are compared with the rules."""
    from services.scheduler.domain import Scheduler

    answers = None
    if scheduler is None and backend == "llm" and llm_cache is not None:
        import httpx

        from evaluation.llm_answers import AnswerCache
        from services.scheduler.settings import SchedulerSettings

        answers = AnswerCache(llm_cache)
        scheduler = Scheduler(http_client=httpx.Client(transport=answers, timeout=SchedulerSettings().llm_timeout_s))
    sched = scheduler or Scheduler()
    stories = load_stories("validation", path)[:QUICK_STORIES] if quick else load_stories(split, path)
    rows, times = [], []
    fallbacks: list[str] = []  # backend llm: characters the rules planned (no usable answer)
    for st in stories:
        t0 = time.perf_counter()
        result = sched.plan_story(st.text, scene_of(st.scene), backend=backend)  # type: ignore[arg-type]
        times.append(time.perf_counter() - t0)
        fell_back = frozenset(n for n, p in tracks(result).items() if p.backend != backend)
        fallbacks += [f"{st.id}:{n}" for n in sorted(fell_back)]
        frames = frames_for(st, result) if frames_for is not None else None
        rows.append(score_story(st, result, frames, fell_back))
    verbs = sum(r["verbs"] for r in rows)
    right = sum(r["verbs_right"] for r in rows)
    diffs = [d for r in rows for d in r["meet_arrival_diff_s"]]
    meets = sum(r["meets"] for r in rows)
    out: dict[str, Any] = {
        "split": "validation" if quick else split, "quick": quick, "stories": len(rows),
        "story_file": str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path),
        "characters": sum(r["characters"] for r in rows),
        "cast_right": sum(r["cast_right"] for r in rows),
        "verbs": verbs, "verbs_right": right, "verbs_right_share": round(right / verbs, 4) if verbs else 1.0,
        "verbs_right_by_fallback": sum(r["verbs_right_by_fallback"] for r in rows),
        "verbs_wrong_character": sum(r["verbs_wrong_character"] for r in rows),
        "meets": meets, "meets_found": sum(r["meets_found"] for r in rows),
        "meets_within_0_5_s": sum(d <= MEET_TOLERANCE_S for d in diffs),
        "meet_arrival_diff_max_s": round(max(diffs), 4) if diffs else None,
        "follows": sum(r["follows"] for r in rows), "follows_found": sum(r["follows_found"] for r in rows),
        "faces": sum(r["faces"] for r in rows), "faces_found": sum(r["faces_found"] for r in rows),
        "min_plan_hip_separation_m": min((r["min_plan_hip_separation_m"] for r in rows), default=None),
        "plan_frames_below_min": sum(r["plan_frames_below_min"] for r in rows),
        "plan_s_median": round(statistics.median(times), 4) if times else None,
        "single_character": unchanged_single(sched, quick),
        "test_split_sha256": split_digest(load_stories("test")),
        "test_split_frozen": split_digest(load_stories("test")) == FROZEN_TEST_SHA256,
        "failures": [{"id": r["id"], "why": r["why"]} for r in rows if r["why"]],
        "backend": backend,
    }
    if backend == "llm":
        out["llm_fallback_characters"] = fallbacks
    if answers is not None:
        out["llm_cache"] = answers.summary()
    if frames_for is not None:
        out["min_frame_hip_separation_m"] = min(r["min_frame_hip_separation_m"] for r in rows)
        out["frames_below_min"] = sum(r["frames_below_min"] for r in rows)
    return out
