"""Benchmark: one retrieval pick over the full database, FAISS against brute-force numpy.

A pick = text stage (cached candidate set per text, as in a running service) + query build +
feature search (`MotionMatcher.pick_set`: the semantic tier's search and, where the tier is
narrower than the candidate set, the whole set's) + seeded choice. Queries are realistic: a
segment text drawn from a fixed list, the pose of a random database frame, the trajectory of
another. The same queries, in the same run, go through
  - bruteforce: numpy weighted squared distance to every database frame, masked to the text
    candidates' frames (the scan FAISS replaces), then the same choice;
  - numpy_candidates: numpy over only the candidates' frames, gathered (a smarter baseline,
    reported for honesty).
`plan_pick_median_ms` times whole picks of a 60 s plan end to end (query built from the plan,
search, choice, alignment, the Pick message). `agreement` is the fraction of queries whose
best frame over the whole candidate set is the same under FAISS and brute force (equal up to
float32 ties).
"""

from __future__ import annotations

import statistics
import time
from typing import TYPE_CHECKING

import numpy as np

from services.retrieval.domain.features import TRAJECTORY_COLUMNS
from services.retrieval.domain.search import bruteforce_search

if TYPE_CHECKING:
    from proto.v1.plan import Plan
    from services.retrieval.domain.matcher import MotionMatcher

TEXTS = (
    "walk",
    "run",
    "walk happily",
    "wave the right hand",
    "bow",
    "raise both hands",
    "walk and turn left",
    "jog slowly",
    "wave goodbye",
    "walk like an old person",
)


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def run(matcher: MotionMatcher, queries: int = 400, seed: int = 0, bruteforce_queries: int = 40) -> dict:
    rng = np.random.default_rng(seed)
    db = matcher.db
    kind = "locomotion"
    frames = np.flatnonzero(matcher.allowed[kind])
    work = []
    for i in range(queries):
        text = TEXTS[i % len(TEXTS)]
        pose, traj = rng.choice(frames, 2)
        q = matcher.normalised[pose].copy()
        q[TRAJECTORY_COLUMNS] = matcher.normalised[traj, TRAJECTORY_COLUMNS]
        work.append((text, q))

    t0 = time.perf_counter()
    matcher.text.embed("a sentence never seen before by this cache")
    uncached_text_ms = (time.perf_counter() - t0) * 1e3
    for text in TEXTS:  # warm the per-text caches, as a running service has
        matcher.candidates(text, kind)

    pick_rng = np.random.default_rng(seed)
    faiss_ms, faiss_best = [], []
    for text, q in work:
        t0 = time.perf_counter()
        cands = matcher.candidates(text, kind)
        costs, found, _ = matcher.pick_set(q, kind, cands)  # the semantic tier's search included
        _, chosen = matcher.choose(costs, found, pick_rng)
        faiss_ms.append((time.perf_counter() - t0) * 1e3)
    for text, q in work[:bruteforce_queries]:  # the whole candidate set's best, for the agreement
        faiss_best.append(int(matcher.search(q, kind, matcher.candidates(text, kind).clip_ids)[1][0]))

    masks = {
        text: matcher.allowed[kind] & np.isin(db.frame_clip, matcher.candidates(text, kind).clip_ids) for text in TEXTS
    }
    weights = matcher.weights[kind] ** 2
    brute_ms, cand_ms, agree = [], [], 0
    for (text, q), best in zip(work[:bruteforce_queries], faiss_best[:bruteforce_queries], strict=True):
        t0 = time.perf_counter()
        costs, found = bruteforce_search(matcher.normalised, weights, q, masks[text], matcher.config.matching.top_k2)
        matcher.choose(costs, found, pick_rng)
        brute_ms.append((time.perf_counter() - t0) * 1e3)
        agree += int(found[0] == best)
        t0 = time.perf_counter()
        idx = np.flatnonzero(masks[text])
        cost = (np.square(matcher.normalised[idx] - q[None, :]) * weights[None, :]).sum(axis=1)
        idx[np.argpartition(cost, matcher.config.matching.top_k2)[: matcher.config.matching.top_k2]]
        cand_ms.append((time.perf_counter() - t0) * 1e3)

    from evaluation.paper_paths import path_plan

    plan_pick_ms = run_state_picks(matcher, path_plan("circle", duration_s=60.0))
    cand_frames = [int(masks[t].sum()) for t in TEXTS]
    med, brute = statistics.median(faiss_ms), statistics.median(brute_ms)
    return {
        "frames": int(db.nframes),
        "indexed_frames": int(matcher.indexes[kind].nvectors),
        "nfeatures": int(matcher.normalised.shape[1]),
        "queries": queries,
        "median_ms": round(med, 4),
        "p99_ms": round(_percentile(faiss_ms, 99), 4),
        "bruteforce_median_ms": round(brute, 3),
        "bruteforce_queries": len(brute_ms),
        "speedup": round(brute / med, 1),
        "numpy_candidates_median_ms": round(statistics.median(cand_ms), 3),
        "agreement": round(agree / len(brute_ms), 3),
        "plan_pick_median_ms": round(plan_pick_ms, 3),
        "candidate_frames_median": int(statistics.median(cand_frames)),
        "text_uncached_ms": round(uncached_text_ms, 2),
        "db_version": db.version,
    }


def run_state_picks(matcher: MotionMatcher, plan: Plan, seed: int = 0) -> float:
    """Median ms per pick of a whole plan, end to end: query, search, choice, alignment, Pick."""
    times, last = [], time.perf_counter()
    for _ in matcher.match_plan(plan, seed=seed, start=None):
        now = time.perf_counter()
        times.append((now - last) * 1e3)
        last = now
    return statistics.median(times)


__all__ = ["run", "run_state_picks"]
