"""Pipeline benchmark: wall time to the first and the last frame, embedded and distributed.

`storymotion bench pipeline --json` prints
    {"60": {"embedded": {"first_frame_s", "total_s", "realtime_factor", "motion_s"}, "distributed": {...}},
     "600": {...}, "blend_method": ..., "machine": ...}
Each shape runs as it is deployed, in its own processes: embedded = `storymotion serve` (every
stage in the gateway's process); distributed = the three stage services and
`storymotion service gateway --mode distributed`, talking HTTP on loopback. The client streams
POST /v1/generate (NDJSON) and times the first "frames" line and the "done" line; medians of
`repeats` runs after one warm-up. The story is examples/stories/park.txt (61 s of motion)
repeated to reach each length.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import statistics
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import httpx

from bench.processes import serving_process

ROOT = Path(__file__).resolve().parents[1]
STORY = (ROOT / "examples" / "stories" / "park.txt").read_text().strip()
STORY_S = 61.0  # motion seconds of one telling of the story in park.json


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def _process(args: list[str], env: dict[str, str], ready_url: str, timeout_s: float = 600.0) -> Iterator[None]:
    log = ROOT / ".run" / f"bench-{Path(args[-1]).name}-{os.getpid()}.log"
    with serving_process(args, {**os.environ, **env}, ready_url, log, ROOT, timeout_s):
        yield


def _serve_stage(name: str, port: int) -> None:
    """Run one stage service (the blender with its streaming WebSocket, which the gateway uses)."""
    import uvicorn

    if name == "blender":
        from services.blender.app import create_app as blender_app
        from services.blender.stream_ws import install_blend_stream

        app = blender_app()
        if not any(getattr(r, "path", "") == "/v1/blend/stream" for r in app.routes):
            install_blend_stream(app)
    elif name == "retrieval":
        from services.retrieval.app import create_app as retrieval_app

        app = retrieval_app()
    else:
        from services.scheduler.app import create_app as scheduler_app

        app = scheduler_app()
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning")


def _time_one(url: str, story: str, method: str) -> tuple[float, float, float]:
    """(seconds to the first frames line, seconds to the done line, motion seconds of the plan)."""
    body = {"story": story, "scene_name": "park", "seed": 0, "blend_method": method}
    t0 = time.perf_counter()
    first = None
    plan_line = ""
    with httpx.stream("POST", url + "/v1/generate", json=body, timeout=600) as r:
        if r.status_code != 200:
            r.read()
            raise RuntimeError(f"generate failed: {r.status_code} {r.text[:300]}")
        for line in r.iter_lines():
            if not plan_line:
                plan_line = line
            elif first is None and line.startswith('{"type":"frames"'):
                first = time.perf_counter() - t0
            elif line.startswith('{"type":"done"'):
                break
            elif line.startswith('{"type":"error"'):
                raise RuntimeError(line[:300])
    total = time.perf_counter() - t0
    return float(first or 0.0), total, float(json.loads(plan_line)["plan"]["duration_s"])


def _measure(url: str, lengths: list[int], method: str, repeats: int) -> dict:
    out = {}
    _time_one(url, STORY, method)  # warm-up (caches, lazy imports)
    for length in lengths:
        story = " ".join([STORY] * max(1, round(length / STORY_S)))
        runs = [_time_one(url, story, method) for _ in range(repeats)]
        first = statistics.median(r[0] for r in runs)
        total = statistics.median(r[1] for r in runs)
        motion_s = runs[0][2]
        out[str(length)] = {
            "first_frame_s": round(first, 4),
            "total_s": round(total, 3),
            "realtime_factor": round(motion_s / total, 1),
            "motion_s": round(motion_s, 2),
            "first_frame_runs_s": [round(r[0], 4) for r in runs],
        }
    return out


def run_bench(lengths: list[int], modes: list[str], repeats: int = 3) -> dict:
    (ROOT / ".run").mkdir(exist_ok=True)
    sm = str(Path(sys.executable).parent / "storymotion")
    env = {"STORYMOTION_MAX_MOTION_S": "3600", "STORYMOTION_GATEWAY_HOST": "127.0.0.1"}
    from services.blender.settings import BlenderSettings

    if not (Path(BlenderSettings().blender_checkpoint_dir) / "pmt.pt").is_file():
        env["STORYMOTION_BLENDER_LOAD_MODEL"] = "false"  # no trained model yet: the baselines only
    results: dict = {str(n): {} for n in lengths}
    method = os.environ.get("STORYMOTION_BENCH_BLEND_METHOD", "")
    for mode in modes:
        with ExitStack() as stack:
            gw = _port()
            if mode == "embedded":
                stack.enter_context(_process([sm, "serve", "--port", str(gw)], env, f"http://127.0.0.1:{gw}/readyz"))
            else:
                urls = {}
                for name in ("scheduler", "retrieval", "blender"):
                    port = _port()
                    urls[name] = f"http://127.0.0.1:{port}"
                    stack.enter_context(
                        _process(
                            [sys.executable, "-m", "bench.bench_pipeline", "serve", name, str(port)],
                            env,
                            f"{urls[name]}/readyz",
                        )
                    )
                stage_env = {**env, **{f"STORYMOTION_{n.upper()}_URL": u for n, u in urls.items()}}
                stack.enter_context(
                    _process(
                        [sm, "service", "gateway", "--mode", "distributed", "--port", str(gw)],
                        stage_env,
                        f"http://127.0.0.1:{gw}/readyz",
                    )
                )
            url = f"http://127.0.0.1:{gw}"
            if not method:
                probe = httpx.post(
                    url + "/v1/generate", json={"story": "He walks to the bench.", "scene_name": "park"}, timeout=120
                )
                method = "pmt" if probe.status_code == 200 else "inertialization"
            for length, numbers in _measure(url, lengths, method, repeats).items():
                results[length][mode] = numbers
    results["blend_method"] = method
    results["machine"] = f"{os.cpu_count()}-core {platform.machine()} CPU, python {platform.python_version()}"
    return results


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "serve":
        _serve_stage(sys.argv[2], int(sys.argv[3]))
    else:
        print(json.dumps(run_bench([60, 600], ["embedded", "distributed"])))
