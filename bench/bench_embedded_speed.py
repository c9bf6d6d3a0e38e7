"""Embedded generation speed of a whole story, in this process (no servers).

`python -m bench.bench_embedded_speed [--runs N] [--story FILE] [--scene NAME]` prints one JSON
object {"code", "story", "frames", "first_frame_s", "total_s", "realtime_factor", "runs",
"machine"}: the gateway's embedded pipeline is built once, then the story (default: the
example park story) is generated N times as an NDJSON stream (every event consumed); times are
medians from `Pipeline.start` to the first frames event and to the last event. It imports the
`gateway` found on sys.path, so a worktree of an older commit (PYTHONPATH=that tree, with its
own STORYMOTION_RETRIEVAL_ARTIFACTS) runs the same measure for a side-by-side comparison.
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import statistics
import time
from pathlib import Path

from motioncore import CANONICAL_FPS


def run(story_file: Path, scene: str, runs: int) -> dict:
    import gateway
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings
    from proto.v1.frames import FrameChunk
    from proto.v1.gateway import GenerateRequest

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    request = GenerateRequest(story=story_file.read_text(), scene_name=scene, format="ndjson", seed=0)
    firsts, totals, frames = [], [], 0
    for _ in range(runs):
        t0 = time.perf_counter()
        first, frames = None, 0
        with pipeline.start(request) as generation:
            for _, payload in generation.events():
                if isinstance(payload, FrameChunk):
                    first = time.perf_counter() - t0 if first is None else first
                    frames += payload.nframes
        totals.append(time.perf_counter() - t0)
        firsts.append(first if first is not None else float("nan"))
    total = statistics.median(totals)
    return {
        "code": str(Path(gateway.__file__).resolve().parent.parent),
        "story": str(story_file),
        "frames": frames,
        "first_frame_s": round(statistics.median(firsts), 4),
        "total_s": round(total, 3),
        "realtime_factor": round(frames / CANONICAL_FPS / total, 1),
        "runs": runs,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
    }


def main() -> None:
    root = Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--story", type=Path, default=root / "examples" / "stories" / "park.txt")
    parser.add_argument("--scene", default="park")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    print(json.dumps(run(args.story, args.scene, args.runs)))


if __name__ == "__main__":
    main()
