"""The real containers: `make containers` (scripts/containers.sh) builds every image,
starts the compose stack, generates through the containerised gateway, kills the blender
container (503 naming the blender) and starts it again (the gateway recovers). Slow: minutes
the first time (images, base image), see bench/RESULTS.md "Hardening"; run with
`pytest -m slow tests/gateway/test_containers.py`. Skipped where no Docker engine answers and
none can be started (not root, or no dockerd)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _engine_possible() -> str | None:
    if shutil.which("docker-compose") is None:
        return "Debian's docker-compose is not installed (apt-get install docker-compose)"
    docker = shutil.which("docker")
    if docker and subprocess.run([docker, "info"], capture_output=True).returncode == 0:
        return None
    if shutil.which("dockerd") and os.geteuid() == 0:
        return None
    return "no Docker engine answers, and none can be started here (root and dockerd needed)"


@pytest.mark.slow
def test_the_compose_stack_runs_answers_and_recovers_from_a_dead_blender(tmp_path: Path) -> None:
    reason = _engine_possible()
    if reason:
        pytest.skip(reason)
    r = subprocess.run(["bash", "scripts/containers.sh"], cwd=ROOT, capture_output=True, text=True, timeout=3600)
    assert r.returncode == 0, r.stderr[-5000:]
    summary = json.loads(r.stdout)
    phases = summary["phases_s"]
    assert summary["frames"] > 0 and "blender" in summary["blender_down_message"]
    assert phases["recovered_after_restart"] < 300 and phases["503_with_blender_killed"] < 25
    assert {"storymotion/gateway:latest", "storymotion/blender:latest", "storymotion/retrieval:latest",
            "storymotion/scheduler:latest"} <= set(summary["images"])
