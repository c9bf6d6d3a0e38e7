"""`make up` / `make down` (scripts/up.sh, scripts/down.sh): the four services and Redis as local
processes, a distributed generation through them, then everything stopped. About 40 s (every
stage loads in its own process): in make test so that it cannot rot (it checks the frames
against the count `done` carries, not the plan's estimate)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest

from tests.gateway.servers import free_port

ROOT = Path(__file__).resolve().parents[2]


def test_make_up_serves_a_distributed_generation_and_make_down_stops_everything() -> None:
    if shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed")
    ports = {name: free_port() for name in ("REDIS", "SCHEDULER", "RETRIEVAL", "BLENDER", "GATEWAY")}
    env = {**os.environ, **{f"STORYMOTION_{k}_PORT": str(v) for k, v in ports.items()}}
    try:
        up = subprocess.run(["bash", "scripts/up.sh"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
        assert up.returncode == 0, up.stdout + up.stderr
        url = f"http://127.0.0.1:{ports['GATEWAY']}"
        assert httpx.get(url + "/readyz", timeout=10).json()["mode"] == "distributed"
        body = {
            "story": "He walks to the fountain. He waves his right hand.",
            "scene_name": "park",
            "blend_method": "inertialization",
        }
        r = httpx.post(url + "/v1/generate", json=body, timeout=120)
        assert r.status_code == 200, r.text
        lines = [json.loads(line) for line in r.text.splitlines()]
        assert lines[0]["type"] == "plan" and lines[-1]["type"] == "done"
        # the plan's count is an estimate (a walk lasts until the character arrives): the stream
        # carries the count its done message states
        streamed = sum(len(m["frames"]) for m in lines if m["type"] == "frames")
        assert streamed == lines[-1]["nframes"], (streamed, lines[-1]["nframes"], lines[0]["nframes"])
        assert abs(streamed - lines[0]["nframes"]) <= 0.1 * lines[0]["nframes"]
        again = subprocess.run(
            ["bash", "scripts/up.sh"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
        )
        assert again.returncode == 0 and "already running" in again.stdout
    finally:
        down = subprocess.run(
            ["bash", "scripts/down.sh"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
        )
    assert down.returncode == 0, down.stderr
    assert not list((ROOT / ".run").glob("*.pid"))
    with pytest.raises(httpx.HTTPError):
        httpx.get(f"http://127.0.0.1:{ports['GATEWAY']}/healthz", timeout=2)
