"""The checks of `make containers` against the running compose stack (scripts/containers.sh).

    check.py GATEWAY_URL API_KEY [--compose docker-compose] [--times k=v,...] [--out summary.json]

Waits for the gateway to be ready, generates a short story through it, kills the blender
container (the gateway must answer 503 naming the blender, with Retry-After), starts it again
(the gateway must generate again), and prints one JSON summary: the phase timings, the image
sizes and each container's memory. Exits non-zero, saying which check failed, otherwise.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from typing import NoReturn

import httpx

STORY = {"story": "He walks to the fountain. He waves his right hand.", "scene_name": "park"}


def fail(message: str) -> NoReturn:
    print(f"containers: FAILED: {message}", file=sys.stderr)
    raise SystemExit(1)


def wait_ready(client: httpx.Client, timeout_s: float) -> float:
    t0 = time.monotonic()
    last = ""
    while time.monotonic() - t0 < timeout_s:
        try:
            r = client.get("/readyz", timeout=5)
            if r.status_code == 200:
                return time.monotonic() - t0
            last = r.text[:200]
        except httpx.HTTPError as exc:
            last = repr(exc)
        time.sleep(2)
    fail(f"the gateway was not ready after {timeout_s:.0f} s: {last}")
    raise AssertionError


def generate(client: httpx.Client) -> tuple[httpx.Response, float]:
    t0 = time.monotonic()
    r = client.post("/v1/generate", json=STORY, timeout=120)
    return r, time.monotonic() - t0


def check_stream(r: httpx.Response) -> int:
    if r.status_code != 200:
        fail(f"generate answered {r.status_code}: {r.text[:300]}")
    lines = [json.loads(line) for line in r.text.splitlines() if line.strip()]
    if not lines or lines[-1].get("type") != "done":
        fail(f"the stream did not end with 'done': {r.text[-300:]}")
    frames = sum(len(m["frames"]) for m in lines if m["type"] == "frames")
    carried = lines[-1].get("nframes") or lines[0]["nframes"]  # generation may revise the plan's estimate
    if frames != carried or frames == 0:
        fail(f"{frames} frames streamed, the stream says it carried {carried}")
    return frames


def sh(command: str) -> str:
    return subprocess.run(shlex.split(command), capture_output=True, text=True, check=True).stdout


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("key")
    ap.add_argument("--compose", default="docker-compose")
    ap.add_argument("--times", default="")
    ap.add_argument("--disk", default="", help="the Docker root folder's size, as du says it")
    ap.add_argument("--out")
    a = ap.parse_args()
    marks = {k: float(v) for k, v in (kv.split("=") for kv in a.times.split(",") if kv)}
    t_up = time.monotonic()
    with httpx.Client(base_url=a.url, headers={"Authorization": f"Bearer {a.key}"}) as client:
        ready_s = wait_ready(client, 900)
        if client.get("/v1/scenes", headers={"Authorization": ""}).status_code != 401:
            fail("the containerised gateway answered without an API key")
        r, first_s = generate(client)
        nframes = check_stream(r)
        _, warm_s = generate(client)
        sh(f"{a.compose} kill blender")
        r, down_s = generate(client)
        body = r.json() if r.headers.get("content-type", "").startswith("application/json") else {}
        message = body.get("error", {}).get("message", "")
        if r.status_code != 503 or "blender" not in message or "Retry-After" not in r.headers:
            fail(f"with the blender killed, generate answered {r.status_code} {r.text[:300]}")
        t_restart = time.monotonic()
        sh(f"{a.compose} start blender")
        recovered_s = None
        while time.monotonic() - t_restart < 300:
            r, _ = generate(client)
            if r.status_code == 200:
                check_stream(r)
                recovered_s = time.monotonic() - t_restart
                break
            time.sleep(2)
        if recovered_s is None:
            fail(f"the gateway did not recover within 300 s of the blender's restart: {r.status_code} {r.text[:200]}")
    images = {}
    for line in sh("docker images --format '{{.Repository}}:{{.Tag}} {{.Size}}'").splitlines():
        name, size = line.split(" ", 1)
        if name.startswith("storymotion/"):
            images[name] = size
    memory = {}
    for line in sh("docker stats --no-stream --format '{{.Name}} {{.MemUsage}}'").splitlines():
        name, usage = line.split(" ", 1)
        memory[name] = usage.split(" / ")[0]
    summary = {
        "phases_s": {
            "base_image": marks.get("base_s"), "package_index": round(marks.get("index_s", 0) - marks.get("base_s", 0)),
            "build": round(marks.get("build_s", 0) - marks.get("index_s", 0)),
            "compose_up_until_healthy": round(marks.get("up_s", 0) - marks.get("build_s", 0)),
            "gateway_ready_after_up": round(ready_s, 1), "first_generate": round(first_s, 2),
            "warm_generate": round(warm_s, 2), "503_with_blender_killed": round(down_s, 2),
            "recovered_after_restart": round(recovered_s, 1), "checks_total": round(time.monotonic() - t_up, 1),
        },
        "frames": nframes,
        "blender_down_message": message,
        "images": images,
        "docker_root_disk": a.disk,
        "container_memory": memory,
    }
    text = json.dumps(summary, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
