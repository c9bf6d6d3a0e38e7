"""Temporal action composition (paper Sec. 4.2, scored automatically instead of a user study).

Protocol: from a seed, draw stories of five (action, style) pairs from the database's
vocabulary (pairs with at least one clip), each action lasting 2.5 s so a story is 12.5 s,
as the paper's 12.5-second, five-motion stories. The story is written in plain English
("A person waves the right hand happily for 2.5 seconds. Then ..."), and planned, matched
and blended by the production pipeline (evaluation.render). Scores:
- action accuracy: share of requested segments where most frames of the requested time span
  come from clips whose content label is the requested action; action+style accuracy also
  requires the clip's style (canonical names: dataset-2's "elderly" = "old", etc.);
- timing error: for each requested segment, |start - requested start| and |end - requested
  end| in seconds, where [start, end) is the run of frames from clips with the requested
  action that overlaps the requested span the most (segments with no such frame are counted
  as missed, not timed);
- transition quality: evaluation.quality around pick boundaries versus inside clips.

Splits (`composition_stories`), as the story benchmark has: "validation" is seed 0's stories,
the ones the retrieval's semantic tier was tuned on (config.yaml `semantic_tier`, bench/RESULTS.md
"Semantics (composition stories)"): tune on it. "test" is drawn from another seed
(TEST_STORY_SEED) with any story that validation also has (the same five pairs in the same
order) left out: frozen, never tuned on; the reported figures come from it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from evaluation.quality import transition_quality
from evaluation.render import render
from evaluation.stages import EvalStages
from proto.v1.plan import Scene
from services.scheduler.domain.vocabulary import canonical_style

ACTION_S = 2.5
SPLITS = ("validation", "test")
VALIDATION_STORY_SEED = 0  # the stories tuned on so far
TEST_STORY_SEED = 20261219  # frozen 2026-12-19: never tune on these
MAX_VALIDATION_STORIES = 1000  # test leaves out any story among validation's first this many
ACTIONS_PER_STORY = 5
CONNECTIVES = ("Then", "After that", "Next", "Then", "Finally")

# Third-person phrases a storyteller would write, per content label.
ACTION_PHRASE: dict[str, str] = {
    "walk": "walks",
    "run": "runs",
    "dash": "dashes",
    "walk-back": "walks backwards",
    "walk-left": "walks to the left",
    "walk-right": "walks to the right",
    "walk-turn-left": "walks and turns left",
    "walk-turn-right": "walks and turns right",
    "bow": "bows",
    "bye": "says bye",
    "byebye": "waves bye-bye",
    "guide": "guides the way",
    "respond": "responds",
    "call": "calls out",
    "punch": "punches",
    "kick": "kicks",
    "slash": "slashes with a sword",
    "dance-short": "dances",
    "dance-long": "dances",
    "wave-both-hands": "waves both hands",
    "wave-left-hand": "waves the left hand",
    "wave-right-hand": "waves the right hand",
    "raise-up-both-hands": "raises both hands",
    "raise-up-left-hand": "raises the left hand",
    "raise-up-right-hand": "raises the right hand",
}
STYLE_ADVERB: dict[str, str] = {
    "normal": "",
    "happy": "happily",
    "sad": "sadly",
    "angry": "angrily",
    "proud": "proudly",
    "not-confident": "timidly",
    "masculinity": "in a masculine way",
    "feminine": "in a feminine way",
    "childish": "like a child",
    "old": "like an old person",
    "tired": "tiredly",
    "active": "energetically",
    "musical": "rhythmically",
    "giant": "like a giant",
    "chimpira": "like a thug",
}


@dataclass(frozen=True)
class Requested:
    action: str  # content label
    style: str  # canonical style name
    start_s: float
    end_s: float


@dataclass(frozen=True)
class CompositionStory:
    text: str
    requested: tuple[Requested, ...]


def vocabulary_pairs(db) -> list[tuple[str, str]]:  # noqa: ANN001 - MotionDatabase
    """Sorted (content, canonical style) pairs that the database has clips for."""
    pairs = set()
    for clip in db.clips:
        style = canonical_style(clip.style) or "normal"
        if clip.content in ACTION_PHRASE and style in STYLE_ADVERB:
            pairs.add((clip.content, style))
    return sorted(pairs)


def make_stories(pairs: list[tuple[str, str]], count: int, seed: int) -> list[CompositionStory]:
    rng = np.random.default_rng(seed)
    stories = []
    for _ in range(count):
        chosen = [pairs[i] for i in rng.choice(len(pairs), size=ACTIONS_PER_STORY, replace=False)]
        sentences, requested = [], []
        for k, (action, style) in enumerate(chosen):
            adverb = STYLE_ADVERB[style]
            verb = ACTION_PHRASE[action] + (f" {adverb}" if adverb else "")
            lead = "A person" if k == 0 else f"{CONNECTIVES[k]} the person"
            sentences.append(f"{lead} {verb} for {ACTION_S:g} seconds.")
            requested.append(Requested(action, style, k * ACTION_S, (k + 1) * ACTION_S))
        stories.append(CompositionStory(" ".join(sentences), tuple(requested)))
    return stories


def composition_stories(pairs: list[tuple[str, str]], count: int, split: str) -> list[CompositionStory]:
    """The first `count` stories of a split (deterministic; the splits share no story)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    if split == "validation":
        return make_stories(pairs, count, VALIDATION_STORY_SEED)
    seen = {s.requested for s in make_stories(pairs, MAX_VALIDATION_STORIES, VALIDATION_STORY_SEED)}
    # make_stories is prefix-stable, so the first N test stories stay the same for any larger N
    drawn = make_stories(pairs, count + MAX_VALIDATION_STORIES, TEST_STORY_SEED)
    out = [s for s in drawn if s.requested not in seen][:count]
    if len(out) < count:
        raise ValueError(f"too few (action, style) pairs ({len(pairs)}) for {count} test stories unlike validation's")
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def score_story(db, story: CompositionStory, frame_content: np.ndarray, frame_style: np.ndarray, fps: float) -> dict:  # noqa: ANN001
    """Per-story scores from the content/style label of the clip behind each output frame."""
    action_ok, both_ok, timing = [], [], []
    missed = 0
    for req in story.requested:
        lo, hi = int(round(req.start_s * fps)), int(round(req.end_s * fps))
        span_content = frame_content[lo:hi]
        span_style = frame_style[lo:hi]
        has_action = span_content == req.action
        action_ok.append(bool(has_action.mean() > 0.5) if span_content.size else False)
        both_ok.append(bool((has_action & (span_style == req.style)).mean() > 0.5) if span_content.size else False)
        runs = [(a, b) for a, b in _runs(frame_content == req.action) if a < hi and b > lo]
        if not runs:
            missed += 1
            continue
        a, b = max(runs, key=lambda r: min(r[1], hi) - max(r[0], lo))
        timing.append(abs(a - lo) / fps)
        timing.append(abs(b - hi) / fps)
    return {"action_ok": action_ok, "both_ok": both_ok, "timing_s": timing, "missed": missed}


def evaluate_composition(
    stages: EvalStages,
    scene: Scene,
    *,
    stories: int,
    seed: int,
    method: str = "pmt",
    pairs: list[tuple[str, str]] | None = None,
    split: str = "test",
) -> tuple[dict, list[dict]]:
    """(summary metrics, per-story rows) over the first `stories` of `split`; `seed` seeds the
    clip choice (story k: seed + k)."""
    db = stages.db
    pairs = pairs or vocabulary_pairs(db)
    clip_content = np.array([c.content or "" for c in db.clips], dtype=object)
    clip_style = np.array([canonical_style(c.style) or "normal" for c in db.clips], dtype=object)
    feet = tuple(db.body_parts.feet)
    rows, action_ok, both_ok, timing, missed = [], [], [], [], 0
    near_slide, far_slide, near_jerk, far_jerk = [], [], [], []
    t0 = time.perf_counter()
    for k, story in enumerate(composition_stories(pairs, stories, split)):
        rendered = render(stages, story=story.text, scene=scene, seed=seed + k, method=method)
        plan = rendered.planned
        clip_ids = np.array([p.clip.clip_id for p in rendered.picks])[rendered.pick_ids]
        s = score_story(db, story, clip_content[clip_ids], clip_style[clip_ids], db.fps)
        q = transition_quality(rendered.positions, rendered.pick_starts[1:], feet, db.fps)
        action_ok += s["action_ok"]
        both_ok += s["both_ok"]
        timing += s["timing_s"]
        missed += s["missed"]
        near_slide.append(q["transition"]["foot_sliding_mps"])
        far_slide.append(q["inside"]["foot_sliding_mps"])
        near_jerk.append(q["transition"]["jerk_mps3"])
        far_jerk.append(q["inside"]["jerk_mps3"])
        rows.append(
            {
                "story": story.text,
                "planned": [
                    f"{seg.action}/{seg.style or 'normal'} {seg.start_s:.2f}-{seg.end_s:.2f}s" for seg in plan.segments
                ],
                "picked": [
                    f"{db.clips[p.clip.clip_id].content}/{db.clips[p.clip.clip_id].style}" for p in rendered.picks
                ],
                "action_ok": s["action_ok"],
                "both_ok": s["both_ok"],
            }
        )
    summary = {
        "split": split,
        "stories": stories,
        "segments": len(action_ok),
        "action_accuracy": round(float(np.mean(action_ok)), 4),
        "action_style_accuracy": round(float(np.mean(both_ok)), 4),
        "timing_error_mean_s": round(float(np.mean(timing)), 3) if timing else None,
        "timing_error_median_s": round(float(np.median(timing)), 3) if timing else None,
        "missed_segments": missed,
        "transition_foot_sliding_mps": round(float(np.mean(near_slide)), 4),
        "inside_foot_sliding_mps": round(float(np.mean(far_slide)), 4),
        "transition_jerk_mps3": round(float(np.mean(near_jerk)), 2),
        "inside_jerk_mps3": round(float(np.mean(far_jerk)), 2),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    return summary, rows
