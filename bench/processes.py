"""A service process for a benchmark: started, waited for until ready, always stopped."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx


@contextmanager
def serving_process(args: list[str], env: dict[str, str], ready_url: str, log_path: Path, cwd: Path,
                    timeout_s: float = 600.0) -> Iterator[subprocess.Popen]:
    """Run `args` (env is its whole environment, output appended to log_path) until
    `ready_url` answers 200; yield the process; SIGTERM it afterwards (killed after 15 s)."""
    log = open(log_path, "ab")  # noqa: SIM115 - closed in finally, after the process
    proc = subprocess.Popen(args, env=env, stdout=log, stderr=log, cwd=cwd)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if httpx.get(ready_url, timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{' '.join(args)} did not become ready (log: {log_path})")
            time.sleep(0.3)
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()
