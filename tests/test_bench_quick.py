"""Every `storymotion bench` command runs in its quick mode (`--quick --json`, a small input, tens
of seconds) in `make test`, so a benchmark that breaks fails CI instead of rotting: each prints
exactly one JSON object on stdout whose figures are sane. The list of commands is read from the
CLI itself: a new benchmark without a quick run here fails `test_every_bench_command_is_run`.
The benchmarks that are modules only (`python -m bench.bench_X`, bench/*.py) run the same way
on their smallest arguments; a new module without a run here fails `test_every_bench_module_is_run`."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from collections.abc import Callable

import pytest

from tests.conftest import REPO


def _finite_positive(*values: object) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in values)


def _db(out: dict) -> None:
    assert out["clips"] == out["clips_limit"] == 8 and out["frames"] > 0
    assert _finite_positive(out["build_from_scratch_s"], out["open_median_s"])


def _scheduler(out: dict) -> None:
    assert out["story_words"] >= 100 and out["segments"] >= 5 and _finite_positive(out["plan_latency_ms_median"])


def _retrieval(out: dict) -> None:
    assert out["queries"] == 20 and out["agreement"] >= 0.9 and _finite_positive(out["median_ms"], out["speedup"])


def _blend(out: dict) -> None:
    assert _finite_positive(out["one_transition_ms"], out["sixty_transitions_ms"])
    assert _finite_positive(out["torch"]["one_transition_ms"])  # the other runtime ran too


def _pipeline(out: dict) -> None:
    for mode in ("embedded", "distributed"):
        row = out["61"][mode]
        assert row["motion_s"] > 55 and _finite_positive(row["first_frame_s"], row["total_s"]), mode
        assert row["first_frame_s"] < row["total_s"]


def _export(out: dict) -> None:
    assert out["frames"] > 0 and _finite_positive(out["generation_s"], out["glb"]["s_per_min"])
    assert out["retarget"] and all(_finite_positive(r["whole_s_per_min"]) for r in out["retarget"].values())


def _load(out: dict) -> None:
    streams, jobs = out["streams"], out["jobs"]
    # every stream ends with `done` after the frames `done` counts (counted against the
    # planned count, nearly every stream would read as an error)
    assert streams["ok"] == 3 and streams["errors"] == 0, streams["error_samples"]
    assert jobs["submitted"] == jobs["completed"] == 4 and jobs["lost"] == 0 and jobs["failed"] == 0


def _cast(out: dict) -> None:
    (row,) = out["per_story"]
    assert row["id"] == "v02-follow" and row["characters"] == 2 and row["whole_equal"]
    assert row["shared_clip_frames"] == 0 and row["close_frames"] == 0
    assert _finite_positive(row["alone_cpu_s"], row["cast_cpu_s"], out["totals"]["cast_over_alone_cpu"])


CHECKS = {"cast": _cast, "db": _db, "scheduler": _scheduler, "retrieval": _retrieval, "blend": _blend,
          "pipeline": _pipeline, "export": _export, "load": _load}


# commands whose quick mode another test file runs (not run twice)
ELSEWHERE = {"hostile": REPO / "tests" / "gateway" / "test_bench_hostile.py",
             "edit": REPO / "tests" / "gateway" / "test_bench_edit.py"}


def test_every_bench_command_is_run() -> None:
    from storymotion.cli import build_cli

    bench = next(g.typer_instance for g in build_cli().registered_groups if g.name == "bench")
    names = {c.name or (c.callback.__name__ if c.callback else "") for c in bench.registered_commands}
    assert names == set(CHECKS) | set(ELSEWHERE)
    for path in ELSEWHERE.values():
        assert "run_bench(quick=True" in path.read_text()


@pytest.mark.parametrize("name", list(CHECKS))
def test_bench_quick_mode_prints_one_sane_json_object(name: str, motion_db) -> None:
    if name == "load" and shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed (make system installs it)")
    proc = subprocess.run([sys.executable, "-m", "storymotion.cli", "bench", name, "--quick", "--json"],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stdout[-2000:]
    CHECKS[name](json.loads(lines[0]))


# python -m bench.<module> with its smallest arguments, and a check of its one JSON object
MODULES: dict[str, tuple[list[str], Callable[[dict], bool]]] = {
    "bench_cli_start": (["--runs", "1"], lambda o: o["runs"] == 1),
    "bench_embedded_speed": (["--runs", "1"], lambda o: o["frames"] > 0 and _finite_positive(o["total_s"])),
    "bench_import": (["--files", "3"], lambda o: o["files"] == o["clips"] == 3 and o["frames"] > 0),
    "bench_llm_plans": (["--split", "validation"], lambda o: o["rules"]["stories"] == 12),
    "bench_output_memory": (["--fps", "30", "--json"], lambda o: o["nframes"] > 0 and o["result_mb"] > 0),
    "bench_foot_lock": (["--no-stories"], lambda o: 0 < o["database_clips_foot_skate"]["all"] < 1),
    "bench_gait_speeds": ([], lambda o: o["constants"]["generated_s"] > 0),
}
CLI_MODULES = {"bench_db", "bench_scheduler", "bench_retrieval", "bench_blend", "bench_pipeline", "bench_export",
               "bench_load", "bench_hostile", "bench_edit",
               "bench_cast"}  # run by the CLI commands above (hostile, edit: ELSEWHERE)


def test_every_bench_module_is_run() -> None:
    modules = {p.stem for p in (REPO / "bench").glob("bench_*.py")}
    assert modules == set(MODULES) | CLI_MODULES


@pytest.mark.parametrize("module", list(MODULES))
def test_bench_module_prints_one_sane_json_object(module: str, motion_db) -> None:
    args, check = MODULES[module]
    proc = subprocess.run([sys.executable, "-m", f"bench.{module}", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stdout[-2000:]
    assert check(json.loads(lines[0])), lines[0][:2000]


def test_bench_cli_start_times_a_one_sentence_plan_too(motion_db):
    proc = subprocess.run([sys.executable, "-m", "bench.bench_cli_start", "--command", "plan", "--runs", "1"],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (line,) = [line for line in proc.stdout.splitlines() if line.strip()]
    out = json.loads(line)
    assert out["command"] == 'storymotion plan --text "a person walks forward" --json'
    row = out[str(REPO.resolve())]
    assert _finite_positive(row["wall_median_s"], row["cpu_median_s"]) and len(row["output_sha256"]) == 64
