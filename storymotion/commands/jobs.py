"""Commands of the jobs part: `storymotion worker` and `storymotion bench load`."""

from __future__ import annotations

import json
import sys
from typing import TYPE_CHECKING, Any

import typer

if TYPE_CHECKING:
    from storymotion.cli import Groups


def register(cli: typer.Typer, groups: Groups) -> None:
    @cli.command("worker")
    def worker(
        redis_url: str = typer.Option(None, "--redis-url", help="Redis URL (default: STORYMOTION_REDIS_URL)."),
        max_jobs: int = typer.Option(None, "--max-jobs", help="Jobs this process runs at once (default 1)."),
    ) -> None:
        """Run generation jobs from the Redis queue (load the models once, then loop until SIGTERM)."""
        from gateway.jobs.settings import JobsSettings
        from gateway.jobs.worker import run_worker

        given: dict[str, Any] = {"redis_url": redis_url, "worker_max_jobs": max_jobs}  # field -> value, any type
        overrides = {k: v for k, v in given.items() if v is not None}
        run_worker(JobsSettings(**overrides))

    @groups.bench.command("load")
    def bench_load(
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
        streams: int = typer.Option(50, "--streams", help="Concurrent streaming generations."),
        jobs: int = typer.Option(200, "--jobs", help="Queued jobs."),
        workers: int = typer.Option(2, "--workers", help="Worker processes."),
        timeout_s: float = typer.Option(900.0, "--timeout", help="Give up on unfinished jobs after this, seconds."),
        fake: bool = typer.Option(False, "--fake", help="Fake stages (tests/gateway/fakes.py), not the models."),
        quick: bool = typer.Option(False, "--quick", help="CI's quick mode: 3 streams, 4 jobs, 1 worker (make test)."),
    ) -> None:
        """Load test on loopback: starts Redis, the gateway and the workers, then stops them."""
        from bench.bench_load import run

        if quick:
            streams, jobs, workers, timeout_s = 3, 4, 1, min(timeout_s, 300.0)
        result = run(streams=streams, jobs=jobs, workers=workers, timeout_s=timeout_s, fake=fake)
        if as_json:
            print(json.dumps(result))
        else:
            print(json.dumps(result, indent=2))
        sys.stdout.flush()
