"""Peak memory of one large JSON result, embedded.

    .venv/bin/python -m bench.bench_output_memory --fps 240 --json

Loads the embedded pipeline, then generates the story (default: about 555 s of motion in the
park) in the one-object JSON format and prints the resident memory after loading and the peak
(ru_maxrss) after the generation, with the size of the result. Run it in its own process: the
peak is the process's. The gateway refuses this request by default (413 output_too_large);
STORYMOTION_MAX_OUTPUT_JOINT_FRAMES raises the bound to measure the encoder anyway.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

STORY = "He walks to the gate. He waits for 9 minutes."


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def run(fps: float, story: str, scene: str) -> dict:
    from gateway.encoders import ENCODERS
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings
    from proto.v1.gateway import GenerateRequest

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    loaded = rss_mb()
    request = GenerateRequest(story=story, scene_name=scene, fps=fps, format="json", blend_method="inertialization")
    t0 = time.perf_counter()
    size = 0
    with pipeline.start(request) as generation:
        nframes = generation.nframes
        for part in ENCODERS["json"](generation):
            size += len(part)
    return {
        "fps": fps, "nframes": nframes, "result_mb": round(size / 2**20, 1),
        "rss_loaded_mb": round(loaded), "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "seconds": round(time.perf_counter() - t0, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fps", type=float, default=240.0)
    ap.add_argument("--story", default=STORY)
    ap.add_argument("--scene", default="park")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = run(a.fps, a.story, a.scene)
    print(json.dumps(out) if a.json else json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
