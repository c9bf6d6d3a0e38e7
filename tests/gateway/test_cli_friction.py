"""What a newcomer meets first: `generate` checks the story and the scene
before it loads the models, with the same message as `plan`; it is quiet by default (`-v` for
the logs); flags do not show a value in the help; a gateway without a job queue says jobs are
off there instead of "try again"."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PARK = ROOT / "examples" / "scenes" / "park.json"


def sm(*args: str, timeout: float = 300) -> tuple[subprocess.CompletedProcess, float]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("STORYMOTION_REDIS")}
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "storymotion.cli", *args], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=timeout)
    return r, time.monotonic() - t0


def _scene(tmp_path: Path, edit) -> Path:
    scene = json.loads(PARK.read_text())
    edit(scene)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    return path


@pytest.mark.parametrize("mistake", ["unknown_place", "inverted_bounds", "no_start", "blank_story"])
def test_generate_checks_first_and_says_what_plan_says(tmp_path: Path, mistake: str) -> None:
    story = tmp_path / "story.txt"
    story.write_text("   " if mistake == "blank_story" else
                     "He walks to the moon." if mistake == "unknown_place" else "He walks to the bench.")
    scene = {"unknown_place": PARK, "blank_story": PARK,
             "inverted_bounds": _scene(tmp_path, lambda s: s["bounds"].update(min=[20, 20])),
             "no_start": _scene(tmp_path, lambda s: s.pop("start"))}[mistake]
    plan, _ = sm("plan", str(story), "--scene", str(scene))
    gen, seconds = sm("generate", str(story), "--scene", str(scene), "-o", str(tmp_path / "x.bvh"))
    assert plan.returncode == gen.returncode == 2, (plan.stderr, gen.stderr)
    assert gen.stderr.strip().splitlines()[-1] == plan.stderr.strip().splitlines()[-1], (plan.stderr, gen.stderr)
    assert seconds < 5, f"generate took {seconds:.1f} s to refuse the input (it loaded the models first?)"
    assert not (tmp_path / "x.bvh").exists()


def test_generate_is_quiet_by_default_and_verbose_with_v(tmp_path: Path) -> None:
    story = tmp_path / "story.txt"
    story.write_text("He walks to the bench.")
    quiet, _ = sm("generate", str(story), "--scene", str(PARK), "-o", str(tmp_path / "a.bvh"),
                  "--blend-method", "inertialization")
    assert quiet.returncode == 0, quiet.stderr
    assert "INFO" not in quiet.stderr and "Loading weights" not in quiet.stderr, quiet.stderr
    assert len(quiet.stderr.strip().splitlines()) <= 2, quiet.stderr  # warnings only, if any
    loud, _ = sm("-v", "generate", str(story), "--scene", str(PARK), "-o", str(tmp_path / "b.bvh"),
                 "--blend-method", "inertialization")
    assert loud.returncode == 0 and "INFO" in loud.stderr, loud.stderr


def test_flags_show_no_value_in_the_help() -> None:
    for command in (["generate", "--help"], ["plan", "--help"], ["db", "info", "--help"]):
        r, _ = sm(*command, timeout=60)
        assert r.returncode == 0
        line = next(ln for ln in r.stdout.splitlines() if "--json" in ln)
        assert "<bool>" not in line and "BOOLEAN" not in line, line


async def test_jobs_without_a_queue_say_they_are_off(monkeypatch: pytest.MonkeyPatch) -> None:
    from tests.jobs.conftest import make_client

    monkeypatch.delenv("STORYMOTION_REDIS_URL", raising=False)
    async with make_client() as c:
        for method, path in (("GET", "/v1/jobs"), ("POST", "/v1/jobs"), ("GET", "/v1/jobs/abc")):
            r = await c.request(method, path, json={"request": {"story": "He walks.", "scene_name": "yard"}})
            assert r.status_code == 501, (path, r.text)
            err = r.json()["error"]
            assert err["type"] == "jobs_not_configured" and "STORYMOTION_REDIS_URL" in err["message"]
            assert "try again" not in err["message"].lower() and "Retry-After" not in r.headers
