"""The server always stops on SIGTERM within its grace period: a request whose worker
thread never returns (a loop on hostile input) used to keep uvicorn waiting for ever."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import httpx

from runtime.localnet import free_port

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

SERVER = textwrap.dedent("""
    import sys, threading
    from fastapi import FastAPI
    from starlette.concurrency import run_in_threadpool
    from runtime.httpserver import run
    from runtime.server_limits import ServerLimits

    app = FastAPI()

    def spin() -> None:
        while True:  # never returns, and never looks at a deadline
            sum(range(1000))

    @app.get("/spin")
    async def spin_route() -> dict:
        await run_in_threadpool(spin)
        return {}

    @app.get("/ok")
    async def ok() -> dict:
        return {"ok": True}

    run(app, "127.0.0.1", int(sys.argv[1]), ServerLimits(shutdown_grace_s=float(sys.argv[2])), log_level="warning")
""")


def test_sigterm_stops_a_server_whose_worker_thread_spins() -> None:
    port, grace = free_port(), 3.0
    proc = subprocess.Popen([sys.executable, "-c", SERVER, str(port), str(grace)], cwd=REPO,
                            env={**os.environ, "PYTHONPATH": REPO}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while True:
            assert time.monotonic() < deadline and proc.poll() is None, "the server did not start"
            try:
                if httpx.get(f"http://127.0.0.1:{port}/ok", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        try:
            httpx.get(f"http://127.0.0.1:{port}/spin", timeout=0.5)
        except httpx.TimeoutException:
            pass  # the client gave up; the thread spins on
        proc.send_signal(signal.SIGTERM)
        started = time.monotonic()
        proc.wait(timeout=grace + 2)
        assert time.monotonic() - started <= grace + 0.5
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
