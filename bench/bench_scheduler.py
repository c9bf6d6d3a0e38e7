"""Scheduler benchmark: plan latency of a long story with the embedded parser.

`storymotion bench scheduler --json` prints {"plan_latency_ms_median": ..., ...}. The plans are
made as the gateway makes them: by the scheduler client of the production pipeline (built by
gateway.pipeline.factory, embedded), with the database's gait speeds and the retrieval
vocabulary for the open-vocabulary step. "warm" runs reuse that client (its scene graph is
cached, as in the service); "cold" runs build a new Scheduler each time (scene graph included)
with the same settings, caption matcher and gait speeds.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
from pathlib import Path

from gateway.pipeline.inprocess import InProcessScheduler
from proto.v1.plan import Scene
from services.scheduler.domain import Scheduler

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "park.json"

_SENTENCES = [
    "Then she walks happily to the fountain and waves her right hand.",
    "After that she runs to the old oak, where she kicks twice.",
    "She strolls slowly to the bench and bows for three seconds.",
    "Like an old man, she walks to the kiosk and raises both hands.",
    "Finally she dashes to the gate and dances for ten seconds.",
    "Tired, she goes back to the pond and says goodbye.",
    "She walks to the statue, punches angrily, then calls out for a moment.",
    "Proudly she marches to the flower bed and waves both hands for 4 seconds.",
    "She hurries to the playground and waits for five seconds.",
    "Then she walks sadly to the fountain where she responds briefly.",
]


def make_story(words: int) -> str:
    out: list[str] = []
    n = 0
    i = 0
    while n < words:
        s = _SENTENCES[i % len(_SENTENCES)]
        out.append(s)
        n += len(s.split())
        i += 1
    return " ".join(out)


def run_bench(words: int = 1000, repeats: int = 30) -> dict:
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    warm = pipeline.stages.scheduler
    if not isinstance(warm, InProcessScheduler):
        raise TypeError("the scheduler benchmark needs the embedded pipeline")
    vocabulary = pipeline.vocabulary()
    scene = Scene.model_validate_json(SCENE.read_text())
    story = make_story(words)
    plan = warm.plan(story, scene, "rules", vocabulary)
    warm_ms, cold_ms, cpu_ms = [], [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        warm.plan(story, scene, "rules", vocabulary)
        warm_ms.append(1e3 * (time.perf_counter() - t))
        cpu_ms.append(1e3 * (time.process_time() - c))
    # a new Scheduler configured as the pipeline's (the factory builds one per process)
    built: Scheduler = warm._scheduler  # the domain object the factory built
    for _ in range(max(3, repeats // 3)):
        t = time.perf_counter()
        cold = InProcessScheduler(Scheduler(built.settings, caption_matcher=built.caption_matcher), warm.gait_speeds)
        cold.plan(story, scene, "rules", vocabulary)
        cold_ms.append(1e3 * (time.perf_counter() - t))
    return {
        "bench": "scheduler",
        "story_words": len(story.split()),
        "segments": len(plan.segments),
        "plan_duration_s": round(plan.duration_s, 2),
        "plan_latency_ms_median": round(statistics.median(warm_ms), 2),
        "plan_latency_ms_p90": round(sorted(warm_ms)[int(0.9 * (len(warm_ms) - 1))], 2),
        "plan_cpu_ms_median": round(statistics.median(cpu_ms), 2),
        "cold_plan_latency_ms_median": round(statistics.median(cold_ms), 2),
        "repeats": repeats,
        "target_ms": 50,
        "python": platform.python_version(),
    }


if __name__ == "__main__":
    print(json.dumps(run_bench()))
