"""Cast benchmark: a story's N characters against each of them generated alone, side by side.

`storymotion bench cast --json` prints
    {"split", "stories", "repeats", "seed", "blend_method", "db_version",
     "per_story": [{"id", "characters", "alone_cpu_s", "alone_wall_s", "cast_cpu_s", "cast_wall_s",
                    "cast_over_alone_cpu", "cast_over_alone_wall", "regenerations", "regenerated_frames",
                    "shared_clip_frames", "close_frames", "frames", "whole_equal"}],
     "totals": {"alone_cpu_s", "cast_cpu_s", "cast_over_alone_cpu", "alone_wall_s", "cast_wall_s",
                "cast_over_alone_wall", "regenerations", "shared_clip_frames", "close_frames",
                "cast_over_alone_cpu_max", "whole_equal"},
     "load_average", "machine"}
Each story of bench/characters/stories.yaml is planned as the gateway plans it (check_request,
the database's gait speeds: a CastPlan) and, in this process on one warm pipeline, generated
`repeats` times each way, alternating so that drift on a shared machine hits both alike:
"alone" = every character as a one-character generation of its plan with its seed (what the
cast gives it), summed; "cast" = generate_cast as the gateway runs it (a thread per
character, the checks and their regenerations). Figures are medians over the repeats; CPU is
this process's `process_time` (all threads), steadier than the wall clock on shared cores.
`whole_equal` (--whole): the cast generated with every regeneration made from the start
(`retakes=False`, as stages that cannot resume do) gives the same picks and frames, bit for bit.
The target (issue "Several characters in one story"): N characters cost no more than N times
one, `cast_over_alone_cpu` <= 1.0. Default stories: the validation ones the previous table
timed (v01, v02, v03, v09, v13, v19); `--split test` times every story of the frozen test split
(report its totals once, never tune on it); --quick: v02 (a follow), one repeat.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from typing import Any

DEFAULT_STORIES = ("v01-wait-while-run-meet", "v02-follow", "v03-old-man-child", "v09-meanwhile", "v13-crossing",
                   "v19-three-follow-chain")
QUICK_STORIES = ("v02-follow",)


def _frames_equal(a, b) -> bool:  # noqa: ANN001 - two CastOutcomes
    import numpy as np

    for x, y in zip(a.runs, b.runs, strict=True):
        if [p.clip for p in x.picks] != [p.clip for p in y.picks]:
            return False
        for name in ("root_positions", "rotations"):
            if not np.array_equal(np.concatenate([getattr(c, name) for c in x.chunks]),
                                  np.concatenate([getattr(c, name) for c in y.chunks])):
                return False
    return True


def _shared_clip_frames(outcome) -> int:  # noqa: ANN001 - CastOutcome
    from gateway.pipeline.cast_spacing import clip_overlaps

    runs = outcome.runs
    return sum(o.stop - o.first for j in range(len(runs)) for i in range(j)
               for o in clip_overlaps(runs[i].picks, runs[i].plan, runs[j].picks, runs[j].plan))


def time_story(pipeline, request, cast, repeats: int, whole: bool) -> dict[str, Any]:  # noqa: ANN001
    """The side-by-side figures of one planned cast (see the module docstring)."""
    from gateway.pipeline.cast import generate_cast, member_seed

    def alone() -> None:
        for i, member in enumerate(cast.characters):
            one = request.model_copy(update={"seed": member_seed(request.seed, i), "format": "json"})
            with pipeline.start(one, plan=member.plan) as generation:
                for _ in generation.events():
                    pass

    def timed(fn):  # noqa: ANN001, ANN202
        wall, cpu = time.perf_counter(), time.process_time()
        out = fn()
        return time.perf_counter() - wall, time.process_time() - cpu, out

    alone()  # warm: lazily loaded models and caches count against neither
    singles, casts = [], []
    outcome = None
    for _ in range(repeats):
        singles.append(timed(alone))
        casts.append(timed(lambda: generate_cast(pipeline, request, cast)))
        outcome = casts[-1][2]
    assert outcome is not None
    row: dict[str, Any] = {
        "characters": len(cast.characters),
        "alone_cpu_s": round(statistics.median(s[1] for s in singles), 3),
        "alone_wall_s": round(statistics.median(s[0] for s in singles), 3),
        "cast_cpu_s": round(statistics.median(c[1] for c in casts), 3),
        "cast_wall_s": round(statistics.median(c[0] for c in casts), 3),
        "regenerations": outcome.regenerations, "regenerated_frames": outcome.regenerated_frames,
        "shared_clip_frames": _shared_clip_frames(outcome), "close_frames": outcome.spacing.close_frames,
        "frames": sum(r.nframes for r in outcome.runs),
        "alone_cpu_runs_s": [round(s[1], 3) for s in singles], "cast_cpu_runs_s": [round(c[1], 3) for c in casts],
    }
    row["cast_over_alone_cpu"] = round(row["cast_cpu_s"] / max(row["alone_cpu_s"], 1e-9), 3)
    row["cast_over_alone_wall"] = round(row["cast_wall_s"] / max(row["alone_wall_s"], 1e-9), 3)
    row["whole_equal"] = _frames_equal(outcome, generate_cast(pipeline, request, cast, retakes=False)) \
        if whole else None
    return row


def run_bench(stories: list[str] | None = None, split: str = "validation", repeats: int = 3, whole: bool = True,
              quick: bool = False, pipeline=None, seed: int = 0) -> dict[str, Any]:  # noqa: ANN001 - Pipeline
    from evaluation.characters import load_stories
    from evaluation.stories import load_scene
    from gateway.validation import check_request
    from proto.v1.cast import CastPlan
    from proto.v1.gateway import GenerateRequest
    from proto.v1.plan import Scene

    if quick:
        stories, split, repeats = list(QUICK_STORIES), "validation", 1
    by_id = {s.id: s for s in load_stories(split)}
    chosen = list(stories) if stories else (list(DEFAULT_STORIES) if split == "validation" else list(by_id))
    missing = [s for s in chosen if s not in by_id]
    if missing:
        raise ValueError(f"no {split} story {', '.join(missing)} in bench/characters/stories.yaml")
    if pipeline is None:
        from evaluation.stages import load_stages

        pipeline = load_stages().pipeline
    from gateway.validation import default_blend_method

    method = default_blend_method(pipeline)
    rows: list[dict[str, Any]] = []
    for story_id in chosen:
        story = by_id[story_id]
        request = GenerateRequest(story=story.text, scene=Scene.model_validate(load_scene(story.scene)), seed=seed,
                                  blend_method=method, format="json")
        cast = check_request(pipeline, request).plan
        if not isinstance(cast, CastPlan):
            rows.append({"id": story_id, "error": "planned as one character"})
            continue
        rows.append({"id": story_id} | time_story(pipeline, request, cast, repeats, whole))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # progress; stdout holds the one object
    ok = [r for r in rows if "error" not in r]
    alone_cpu, cast_cpu = sum(r["alone_cpu_s"] for r in ok), sum(r["cast_cpu_s"] for r in ok)
    alone_wall, cast_wall = sum(r["alone_wall_s"] for r in ok), sum(r["cast_wall_s"] for r in ok)
    totals = {
        "stories": len(ok), "characters": sum(r["characters"] for r in ok),
        "alone_cpu_s": round(alone_cpu, 3), "cast_cpu_s": round(cast_cpu, 3),
        "cast_over_alone_cpu": round(cast_cpu / max(alone_cpu, 1e-9), 3),
        "alone_wall_s": round(alone_wall, 3), "cast_wall_s": round(cast_wall, 3),
        "cast_over_alone_wall": round(cast_wall / max(alone_wall, 1e-9), 3),
        "cast_over_alone_cpu_max": max((r["cast_over_alone_cpu"] for r in ok), default=None),
        "regenerations": sum(r["regenerations"] for r in ok),
        "shared_clip_frames": sum(r["shared_clip_frames"] for r in ok),
        "close_frames": sum(r["close_frames"] for r in ok),
        "whole_equal": all(r["whole_equal"] for r in ok) if whole else None,
    }
    return {
        "split": split, "stories": chosen, "repeats": repeats, "seed": seed, "blend_method": method,
        "db_version": pipeline.db.version, "quick": quick, "per_story": rows, "totals": totals,
        "errors": [r for r in rows if "error" in r],
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "machine": f"{platform.machine()} CPU x{os.cpu_count()}, python {platform.python_version()}",
    }


def main(argv: list[str] | None = None) -> None:
    import argparse

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stories", default=None, help="story ids, comma-separated (default: the split's set)")
    p.add_argument("--split", default="validation", choices=("validation", "test"))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--no-whole", action="store_true", help="skip the whole-regeneration equality check")
    p.add_argument("--quick", action="store_true")
    a = p.parse_args(argv)
    out = run_bench(a.stories.split(",") if a.stories else None, a.split, a.repeats, not a.no_whole, a.quick)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
