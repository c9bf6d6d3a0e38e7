"""`storymotion eval all`: the three sub-tasks in one run, and the report.

Sizes: the full run uses 50 start poses per path, 50 composition stories and 256 blending
windows per transition length from the validation split (target: under 20 minutes on this
2-core machine); `--quick` uses 2 start poses, 4 stories and 8 windows per length (under
2 minutes; the tests run it). Composition reports its frozen test split unless
`composition_split="validation"` (evaluation.composition: validation is what was tuned on).
The story benchmark (evaluation.stories) runs its validation
split in quick mode and both splits in a full run. `--data DIR` takes a folder of BVH files
with their label files (the dataset's layout, or captions.jsonl) as the evaluation set
instead of the built-in split: its files are the blending windows, its (content, style)
labels the composition vocabulary, and its poses the trajectory start poses (each mapped to
the nearest database pose, since retrieval starts from a database frame).
"""

from __future__ import annotations

import logging
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from evaluation.composition import evaluate_composition, vocabulary_pairs
from evaluation.report import write_report
from evaluation.stages import EvalStages, load_stages
from evaluation.stories import StoryTrace, load_stories, run_stories
from evaluation.trajectory import evaluate_trajectory_following
from motioncore.bvh import bvh_to_motion, read_bvh
from proto.v1.plan import Scene
from proto.v1.retrieval import StartPose
from services.scheduler.domain.vocabulary import canonical_style

log = logging.getLogger("storymotion.eval")

REPO = Path(__file__).resolve().parent.parent
COMPOSITION_SCENE = REPO / "examples" / "scenes" / "park.json"


def start_pool_from_data(stages: EvalStages, data_dir: Path, count: int, seed: int) -> list[StartPose]:
    """Start poses from an evaluation folder, each mapped to the nearest database frame
    (mean over joints of 1 - |<q_eval, q_db>| on local rotations, over allowed start frames)."""
    from motiondb.sources import list_sources

    listing = list_sources(data_dir, stages.db.path.parent / "eval-cache")
    if not listing.clips:
        raise ValueError(f"no usable BVH file in {data_dir}")
    rng = np.random.default_rng(seed)
    allowed = np.flatnonzero(stages.matcher.allowed["locomotion"])
    pool = rng.choice(allowed, size=min(len(allowed), 40_000), replace=False)
    db_rot = np.asarray(stages.db.rotations[np.sort(pool)], dtype=float)
    pool = np.sort(pool)
    poses = []
    for _ in range(count):
        clip = listing.clips[int(rng.integers(len(listing.clips)))]
        motion = bvh_to_motion(read_bvh(clip.path))
        q = motion.rotations[int(rng.integers(motion.nframes))]
        q = q[None, 1:] if q.shape[0] == db_rot.shape[1] else None
        if q is None:
            raise ValueError(f"{clip.name} does not have the database's {db_rot.shape[1]} joints")
        cost = (1.0 - np.abs(np.sum(db_rot[:, 1:] * q, axis=-1))).mean(axis=1)
        frame = int(pool[int(np.argmin(cost))])
        cid = int(stages.db.frame_clip[frame])
        poses.append(StartPose(clip_id=cid, frame=frame - stages.db.clips[cid].start))
    return poses


def data_pairs(stages: EvalStages, data_dir: Path) -> list[tuple[str, str]]:
    from motiondb.sources import list_sources

    listing = list_sources(data_dir, stages.db.path.parent / "eval-cache")
    wanted = {(c.content, canonical_style(c.style) or "normal") for c in listing.clips if c.content}
    pairs = sorted(wanted & set(vocabulary_pairs(stages.db)))
    if len(pairs) < 5:
        raise ValueError(f"{data_dir} names only {len(pairs)} (action, style) pairs the database knows; need 5")
    return pairs


def run_story_benchmark(
    stages: EvalStages, split: str, count: int | None, seed: int, method: str
) -> tuple[dict, list[StoryTrace]]:
    """The story benchmark on the run's production pipeline."""
    chosen = load_stories(split, count)
    results, story_traces = run_stories(chosen, stages=stages, seed=seed, method=method)
    return {"split": split} | results, story_traces


def eval_all(
    report_dir: Path,
    *,
    quick: bool = False,
    seed: int = 0,
    data_dir: Path | None = None,
    method: str = "pmt",
    stages: EvalStages | None = None,
    story_count: int | None = None,
    composition_split: str = "test",
) -> dict:
    from services.blender.training.evaluate import evaluate_blend

    t0 = time.perf_counter()
    stages = stages or load_stages()
    starts, stories = (2, 4) if quick else (50, 50)
    results: dict = {
        "config": {
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "machine": f"{platform.machine()} {platform.node()} ({platform.processor() or 'cpu'})",
            "seed": seed,
            "quick": quick,
            "method": method,
            "composition_split": composition_split,
            "db_version": stages.db.version,
            "db_frames": stages.db.nframes,
            "data": str(data_dir) if data_dir else None,
            "command": "storymotion " + " ".join(shlex.quote(a) for a in sys.argv[1:])
            if sys.argv[1:2] == ["eval"]
            else f"storymotion eval all --report {report_dir}" + (" --quick" if quick else "") + f" --seed {seed}",
        }
    }

    pool = start_pool_from_data(stages, data_dir, starts, seed) if data_dir else None
    log.info("trajectory following: %d start poses x 3 paths", starts)
    paths, traces = evaluate_trajectory_following(stages, starts=starts, seed=seed, method=method, start_pool=pool)
    results["trajectory"] = {"starts": starts, "paths": paths}

    log.info("temporal action composition: %d stories", stories)
    scene = Scene.model_validate_json(COMPOSITION_SCENE.read_text())
    pairs = data_pairs(stages, data_dir) if data_dir else None
    summary, rows = evaluate_composition(stages, scene, stories=stories, seed=seed, method=method, pairs=pairs,
                                         split=composition_split)
    results["composition"] = {"summary": summary, "stories": rows}
    # Transition quality of every blend method on the same stories (the pipeline's view of the
    # blending ablation: foot sliding and jerk around real clip junctions).
    by_method = {}
    for other in stages.methods:
        s, _ = evaluate_composition(stages, scene, stories=min(stories, 20), seed=seed, method=other, pairs=pairs,
                                    split=composition_split)
        by_method[other] = {
            k: s[k]
            for k in (
                "transition_foot_sliding_mps",
                "inside_foot_sliding_mps",
                "transition_jerk_mps3",
                "inside_jerk_mps3",
            )
        }
    results["composition"]["transitions_by_method"] = by_method

    log.info("motion blending")
    tb = time.perf_counter()
    table = evaluate_blend(stages.blender, data=data_dir, per_length=8 if quick else 256, seed=seed)
    meta = table.pop("_meta", {})
    results["blending"] = {
        "table": table,
        "meta": meta,
        "source": str(data_dir) if data_dir else "the validation split (motiondb.splits)",
        "seconds": round(time.perf_counter() - tb, 1),
    }

    story_split = "validation" if quick else "all"
    log.info("story benchmark: %s split", story_split)
    story_rows, story_traces = run_story_benchmark(stages, story_split, story_count, seed, method)
    results["stories"] = story_rows

    results["seconds"] = round(time.perf_counter() - t0, 1)
    report = write_report(Path(report_dir), results, traces, stages.db.fps, story_traces)
    results["report"] = str(report)
    return results
