"""CLI start: wall, CPU time and peak memory of `storymotion generate` on a short story,
or of `storymotion plan` of one sentence (`--command plan`).

    .venv/bin/python -m bench.bench_cli_start [--runs 5] [--command generate|plan] [--scene FILE]
        [--pycache-prefix DIR] [--repo DIR ...]

Runs `storymotion generate` in fresh processes, one after another (alternating between the
checkouts given with --repo), on the 11-second park story (--scene, default the park); the
retrieval artifacts must already be built (this measures the start "after the first build").
`--command plan` runs `storymotion plan --text "a person walks forward" --json` instead: on the
open floor, or in --scene when given. Prints JSON per checkout: the
median, minimum and maximum wall seconds, the median CPU seconds (user + system: where other
jobs hold the cores, CPU time says better than the wall what an idle machine would take), the
largest max RSS, the 1-minute load average before each run and the output's SHA-256 (one
value when every run wrote the same file); and the same for `python -c "import torch"`.

With PYTHONDONTWRITEBYTECODE set (some sandboxes set it) Python compiles every project module
on every start; --pycache-prefix lets the runs keep their bytecode elsewhere, as a normal
install keeps it beside the sources.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STORY = "He walks to the fountain. He waves his right hand.\n"
PLAN_TEXT = "a person walks forward"
PARK = "examples/scenes/park.json"


def _timed(cmd: list[str], env: dict[str, str], cwd: str, stdout: Path | None = None) -> tuple[float, float, float]:
    """One run: (wall s, CPU s, max RSS MB) of the child alone, from wait4's rusage; its stdout
    into the file `stdout` (else discarded)."""
    started = time.perf_counter()
    out = stdout.open("wb") if stdout is not None else subprocess.DEVNULL
    try:
        proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=out, stderr=subprocess.PIPE)
    finally:
        if stdout is not None:
            out.close()  # type: ignore[union-attr]
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - started
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {err[-2000:]}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def _summary(runs: list[tuple[float, float, float]], loads: list[float]) -> dict:
    walls = [r[0] for r in runs]
    return {
        "wall_median_s": round(statistics.median(walls), 2), "wall_min_s": round(min(walls), 2),
        "wall_max_s": round(max(walls), 2), "cpu_median_s": round(statistics.median(r[1] for r in runs), 2),
        "max_rss_mb": round(max(r[2] for r in runs)), "load_1min": [round(x, 2) for x in loads],
    }


def run(runs: int, scene: str | None, pycache_prefix: str | None, repos: list[str],
        command: str = "generate") -> dict:
    env = dict(os.environ)
    if pycache_prefix:
        env["PYTHONPYCACHEPREFIX"] = pycache_prefix
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    # `python -c` puts the working directory first on sys.path, so each checkout runs its own code
    # (the installed `storymotion` script would import the editable install's).
    cli = [sys.executable, "-c", "import sys; from storymotion.cli import main; sys.exit(main())"]
    bytecode = "written" if pycache_prefix or not env.get("PYTHONDONTWRITEBYTECODE") else "not written"
    if command == "generate":
        scene = scene or PARK
        shown = f"storymotion generate story.txt --scene {scene} -o out.bvh"
        story_text = STORY.strip()
    else:
        shown = f'storymotion plan --text "{PLAN_TEXT}" --json' + (f" --scene {scene}" if scene else "")
        story_text = PLAN_TEXT
    out_doc: dict = {"runs": runs, "command": shown, "story": story_text, "bytecode": bytecode}
    with tempfile.TemporaryDirectory(prefix="storymotion-bench-cli-") as tmp:
        story = Path(tmp) / "story.txt"
        story.write_text(STORY)
        outs = {repo: Path(tmp) / f"out{i}.{'bvh' if command == 'generate' else 'json'}"
                for i, repo in enumerate(repos)}

        def once(repo: str) -> tuple[float, float, float]:
            where = ["--scene", str(Path(repo) / scene)] if scene else []
            if command == "generate":
                return _timed([*cli, "generate", str(story), *where, "-o", str(outs[repo])], env, repo)
            return _timed([*cli, "plan", "--text", PLAN_TEXT, "--json", *where], env, repo, stdout=outs[repo])

        for repo in repos:
            once(repo)  # warm-up: page cache, bytecode, derived arrays
        results: dict[str, list] = {r: [] for r in repos}
        loads: dict[str, list] = {r: [] for r in repos}
        digests: dict[str, set] = {r: set() for r in repos}
        for _ in range(runs):  # alternated, so that every checkout sees the same load
            for repo in repos:
                loads[repo].append(os.getloadavg()[0])
                results[repo].append(once(repo))
                digests[repo].add(hashlib.sha256(outs[repo].read_bytes()).hexdigest())
        for repo in repos:
            summary = _summary(results[repo], loads[repo])
            summary["output_sha256"] = sorted(digests[repo]) if len(digests[repo]) > 1 else digests[repo].pop()
            out_doc[repo] = summary
    torch_runs, torch_loads = [], []
    for _ in range(runs):
        torch_loads.append(os.getloadavg()[0])
        torch_runs.append(_timed([sys.executable, "-c", "import torch"], env, repos[0]))
    out_doc["import_torch"] = _summary(torch_runs, torch_loads)
    return out_doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--command", choices=("generate", "plan"), default="generate")
    ap.add_argument("--scene", default=None, help=f"Scene file (generate: default {PARK}; plan: the open floor).")
    ap.add_argument("--pycache-prefix", default=None)
    ap.add_argument("--repo", action="append", default=None,
                    help="A checkout to run (repeat to alternate several, e.g. git worktrees before and after "
                    "a change; each needs the database: a .cache link); default: this one.")
    a = ap.parse_args()
    repos = [str(Path(r).resolve()) for r in (a.repo or [Path(__file__).resolve().parents[1]])]
    print(json.dumps(run(a.runs, a.scene, a.pycache_prefix, repos, a.command)))


if __name__ == "__main__":
    main()
