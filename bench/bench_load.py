"""Load test on loopback: 50 concurrent streaming generations and 200 queued jobs at once.

`storymotion bench load --json` starts everything itself and stops it, whatever happens:
a `redis-server` (AOF, fsync always) on a free port from 6390 up, the gateway (uvicorn, API
key required, every stage embedded) and N workers (`storymotion worker`). Then, at the same
time: `streams` clients POST /v1/generate (NDJSON) and read to the end, and one client submits
`jobs` jobs (batches of 50, idempotency keys) and polls until every job is final or `timeout_s`.

A stream is ok when it answered 200 and ended with a 'done' message after exactly the
number of frames that message carries (a stream's plan message states the planned count, an
estimate: locomotion lasts until the character arrives; `done` revises it). A job is lost
when it was accepted (202) but never reached a final state (or its record vanished).
Only 127.0.0.1 is contacted; every wait is bounded.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import BinaryIO

import httpx

from runtime.localnet import free_port

log = logging.getLogger("storymotion.bench.load")
logging.getLogger("httpx").setLevel(logging.WARNING)
ROOT = Path(__file__).resolve().parent.parent

# Small stories of the example park scene (about 10 to 15 s of motion each).
STORIES = [
    "A young man walks happily to the fountain. He waves his right hand for three seconds.",
    "He runs to the old oak and kicks the tree twice.",
    "After that he strolls to the bench, where he bows.",
    "He dances by the pond for five seconds and walks back to the gate.",
]


def _pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    return round(v[min(len(v) - 1, int(round(q * (len(v) - 1))))], 3)


class Processes:
    """Everything the benchmark started; `stop()` ends each one by its own pid."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.logs: dict[str, BinaryIO] = {}  # name -> its open log, closed in stop()

    def start(self, name: str, cmd: list[str], env: dict[str, str]) -> subprocess.Popen:
        out = open(self.tmp / f"{name}.log", "wb")  # noqa: SIM115 - closed in stop()
        p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
        self.logs[name] = out
        self.procs.append((name, p))
        return p

    def stop(self) -> None:
        for _, p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 15
        for name, p in reversed(self.procs):
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop on SIGTERM; killing it", name)
                p.kill()
                p.wait(5)
            self.logs[name].close()

    def tail(self, name: str, n: int = 2000) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace")[-n:] if path.exists() else ""


async def _wait_ready(base: str, headers: dict, redis_port: int, workers: int, procs: Processes,
                      timeout: float) -> None:
    import redis.asyncio as aioredis

    r = aioredis.Redis(host="127.0.0.1", port=redis_port)
    deadline = time.monotonic() + timeout
    try:
        async with httpx.AsyncClient(timeout=5) as c:
            while time.monotonic() < deadline:
                for name, p in procs.procs:
                    if p.poll() is not None:
                        raise RuntimeError(f"{name} exited with {p.returncode}:\n{procs.tail(name)}")
                try:
                    ready = (await c.get(f"{base}/readyz", headers=headers)).status_code == 200
                except httpx.HTTPError:
                    ready = False
                live = [k async for k in r.scan_iter("storymotion:v1:worker:*")]
                if ready and len(live) >= workers:
                    return
                await asyncio.sleep(0.5)
    finally:
        await r.aclose()
    raise RuntimeError(f"gateway/workers not ready in {timeout} s:\n{procs.tail('gateway')}")


async def _stream(c: httpx.AsyncClient, base: str, i: int, scene: str) -> dict:
    body = {"story": STORIES[i % len(STORIES)], "scene_name": scene, "seed": i, "format": "ndjson"}
    t0 = time.perf_counter()
    first = None
    frames = 0
    planned = nframes = None
    last = None
    try:
        async with c.stream("POST", f"{base}/v1/generate", json=body) as r:
            if r.status_code != 200:
                await r.aread()
                return {"ok": False, "error": f"HTTP {r.status_code}: {r.text[:200]}"}
            async for line in r.aiter_lines():
                if not line:
                    continue
                msg = json.loads(line)
                last = msg["type"]
                if last == "plan":
                    planned = msg["nframes"]
                elif last == "done":
                    nframes = msg["nframes"]  # as generated
                elif last == "frames":
                    if first is None:
                        first = time.perf_counter() - t0
                    frames += len(msg["frames"])
                elif last == "error":
                    return {"ok": False, "error": msg["error"]["message"]}
    except httpx.HTTPError as exc:
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    ok = last == "done" and nframes is not None and frames == nframes
    return {"ok": ok, "total_s": time.perf_counter() - t0, "first_frame_s": first,
            "planned_frames": planned, "frames": frames,
            "error": None if ok else f"ended with {last!r} after {frames}/{nframes} frames (planned {planned})"}


async def _jobs(c: httpx.AsyncClient, base: str, n: int, scene: str, run_id: str, timeout_s: float) -> dict:
    accepted: dict[str, float] = {}
    t0 = time.perf_counter()
    batch = 50
    for start in range(0, n, batch):
        specs = [{"story": STORIES[i % len(STORIES)], "scene_name": scene, "seed": i, "format": "json",
                  "idempotency_key": f"{run_id}-{i}"} for i in range(start, min(n, start + batch))]
        for attempt in range(5):  # a 503 / 429 is retried with the same keys: no duplicates
            r = await c.post(f"{base}/v1/jobs", json={"batch": specs})
            if r.status_code == 202:
                now = time.perf_counter()
                for job in r.json()["jobs"]:
                    accepted.setdefault(job["id"], now)
                break
            await asyncio.sleep(float(r.headers.get("Retry-After", "1")))
            log.warning("batch at %d: HTTP %d (attempt %d)", start, r.status_code, attempt + 1)
    final: dict[str, tuple[str, float]] = {}
    deadline = time.perf_counter() + timeout_s
    while len(final) < len(accepted) and time.perf_counter() < deadline:
        await asyncio.sleep(1.0)
        offset = 0
        while True:  # the listing, 500 at a time
            r = await c.get(f"{base}/v1/jobs", params={"offset": offset, "limit": 500})
            if r.status_code != 200:
                break
            page = r.json()["jobs"]
            now = time.perf_counter()
            for job in page:
                if job["id"] in accepted and job["status"] in ("complete", "failed", "cancelled") \
                        and job["id"] not in final:
                    final[job["id"]] = (job["status"], now)
            if len(page) < 500:
                break
            offset += 500
    completed = [j for j, (s, _) in final.items() if s == "complete"]
    span = (max(t for _, t in final.values()) - t0) if final else None
    latencies = [final[j][1] - accepted[j] for j in completed]
    return {
        "submitted": len(accepted),
        "completed": len(completed),
        "failed": sum(1 for s, _ in final.values() if s != "complete"),
        "lost": len(accepted) - len(final),
        "jobs_per_min": round(len(completed) / span * 60, 1) if span else 0.0,
        "latency_p50_s": _pct(latencies, 0.5),
        "span_s": round(span, 1) if span else None,
    }


async def _drive(base: str, key: str, streams: int, jobs: int, scene: str, run_id: str, timeout_s: float) -> dict:
    headers = {"Authorization": f"Bearer {key}"}
    limits = httpx.Limits(max_connections=streams + 10, max_keepalive_connections=streams + 10)
    async with httpx.AsyncClient(headers=headers, timeout=httpx.Timeout(timeout_s, connect=10),
                                 limits=limits) as c:
        t0 = time.perf_counter()
        stream_tasks = [asyncio.create_task(_stream(c, base, i, scene)) for i in range(streams)]
        job_task = asyncio.create_task(_jobs(c, base, jobs, scene, run_id, timeout_s))
        try:
            results = await asyncio.wait_for(asyncio.gather(*stream_tasks), timeout_s)
        except TimeoutError:
            results = [t.result() if t.done() else {"ok": False, "error": "timeout"} for t in stream_tasks]
            for t in stream_tasks:
                t.cancel()
        streams_wall = time.perf_counter() - t0
        job_result = await job_task
    ok = [r for r in results if r["ok"]]
    errors = [r["error"] for r in results if not r["ok"]]
    totals = [r["total_s"] for r in ok]
    firsts = [r["first_frame_s"] for r in ok if r["first_frame_s"] is not None]
    return {
        "streams": {"ok": len(ok), "errors": len(errors), "p50_s": _pct(totals, 0.5), "p99_s": _pct(totals, 0.99),
                    "first_frame_p50_s": _pct(firsts, 0.5), "first_frame_p99_s": _pct(firsts, 0.99),
                    "wall_s": round(streams_wall, 1), "error_samples": errors[:3],
                    "revised": sum(1 for r in ok if r["planned_frames"] != r["frames"])},  # done's count differed
        "jobs": job_result,
    }


def run(streams: int = 50, jobs: int = 200, workers: int = 2, timeout_s: float = 900.0, fake: bool = False) -> dict:
    if shutil.which("redis-server") is None:
        raise SystemExit("redis-server is not installed (scripts/setup-system.sh installs it)")
    key = "storymotion_bench_" + secrets.token_urlsafe(24)
    from gateway.security.keys import hash_key

    tmp = Path(tempfile.mkdtemp(prefix="storymotion-bench-load-"))
    procs = Processes(tmp)
    redis_port, gw_port = free_port(6390), free_port(8800)
    base = f"http://127.0.0.1:{gw_port}"
    env = {
        **os.environ, "PYTHONPATH": str(ROOT), "STORYMOTION_REDIS_URL": f"redis://127.0.0.1:{redis_port}/0",
        "STORYMOTION_API_KEYS": f"bench=sha256:{hash_key(key)}",
        "STORYMOTION_MAX_STREAMS_PER_KEY": str(streams + 10), "STORYMOTION_RATE_PER_S": "500",
        "STORYMOTION_RATE_BURST": "1000", "STORYMOTION_GATEWAY_MODE": "embedded",
    }
    scene = "park"
    if fake:
        env.update({"STORYMOTION_WORKER_PIPELINE_FACTORY": "tests.jobs.factories:slow_fake_pipeline",
                    "STORYMOTION_TEST_PICK_DELAY_S": "0"})
        scene = "yard"
    app = "tests.jobs.apps:fake_app" if fake else "gateway.app:create_app"
    (tmp / "redis").mkdir()
    try:
        procs.start("redis", ["redis-server", "--port", str(redis_port), "--bind", "127.0.0.1", "--dir",
                              str(tmp / "redis"), "--appendonly", "yes", "--appendfsync", "always", "--save", ""], env)
        procs.start("gateway", [sys.executable, "-m", "uvicorn", "--factory", app, "--host", "127.0.0.1",
                                "--port", str(gw_port), "--log-level", "warning"], env)
        for i in range(workers):
            procs.start(f"worker-{i}", [sys.executable, "-m", "storymotion.cli", "worker"], env)
        t0 = time.perf_counter()
        asyncio.run(_wait_ready(base, {"Authorization": f"Bearer {key}"}, redis_port, workers, procs, 300))
        startup_s = time.perf_counter() - t0
        log.info("ready in %.1f s; %d streams + %d jobs", startup_s, streams, jobs)
        result = asyncio.run(_drive(base, key, streams, jobs, scene, secrets.token_hex(4), timeout_s))
        result["config"] = {"streams": streams, "jobs": jobs, "workers": workers, "gateway_replicas": 1,
                            "stages": "fake" if fake else "embedded", "startup_s": round(startup_s, 1),
                            "stories": "4 park sentences, 10-15 s of motion each", "cpus": os.cpu_count()}
        return result
    finally:
        procs.stop()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":  # python -m bench.bench_load
    logging.basicConfig(level=logging.INFO, stream=sys.stderr)
    print(json.dumps(run()))
