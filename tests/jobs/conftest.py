"""A real redis-server and real worker processes, started by the tests and always stopped.

`redis_server()` starts `redis-server` on a free loopback port from 6390 up, AOF on with
fsync on every write (what docker-compose.yml runs), in a temporary folder; `workers(n)`
starts `storymotion worker` processes on fake stages (tests/jobs/factories.py). Every process
is killed by the fixture's finalizer, whatever the test did.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest
import redis as redis_sync

from runtime import localnet

ROOT = Path(__file__).resolve().parents[2]
KEY_A = "storymotion_test_key_aaaaaaaaaaaaaaaa"
KEY_B = "storymotion_test_key_bbbbbbbbbbbbbbbb"

if subprocess.run(["which", "redis-server"], capture_output=True).returncode != 0:  # pragma: no cover
    pytest.skip("redis-server is not installed (scripts/setup-system.sh installs it)", allow_module_level=True)


def free_port(start: int = 6390) -> int:
    return localnet.free_port(start)


@dataclass
class RedisServer:
    port: int
    dir: Path
    proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        self.proc = subprocess.Popen(
            ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--dir", str(self.dir),
             "--appendonly", "yes", "--appendfsync", "always", "--save", "", "--protected-mode", "yes",
             "--logfile", str(self.dir / "redis.log")],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                if self.client().ping():
                    return
            except redis_sync.exceptions.ConnectionError:
                time.sleep(0.05)
        raise RuntimeError(f"redis-server did not start on {self.port}")

    def client(self) -> redis_sync.Redis:
        return redis_sync.Redis(host="127.0.0.1", port=self.port, socket_connect_timeout=1)

    def kill(self) -> None:
        """SIGKILL: no shutdown save; only what the AOF holds survives."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(10)
        self.proc = None

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.proc = None


@pytest.fixture
def redis_server(tmp_path: Path) -> Iterator[RedisServer]:
    server = RedisServer(free_port(), tmp_path / "redis")
    server.dir.mkdir()
    server.start()
    try:
        yield server
    finally:
        server.kill()


@dataclass
class Workers:
    redis: RedisServer
    log_dir: Path
    env: dict[str, str]
    procs: list[subprocess.Popen] = field(default_factory=list)

    def start(self, n: int = 1, ready_timeout: float = 60, **env: str) -> list[subprocess.Popen]:
        started = []
        for _ in range(n):
            e = {**os.environ, **self.env, **env}
            log = open(self.log_dir / f"worker-{len(self.procs)}.log", "wb")  # noqa: SIM115 - closed with the proc
            p = subprocess.Popen([sys.executable, "-m", "storymotion.cli", "worker"], cwd=ROOT, env=e,
                                 stdout=log, stderr=subprocess.STDOUT)
            p.log = log  # type: ignore[attr-defined]
            self.procs.append(p)
            started.append(p)
        self.wait_ready(started, ready_timeout)
        return started

    def wait_ready(self, procs: list[subprocess.Popen], timeout: float = 60) -> None:
        """Until each process has its heartbeat key in Redis (the pipeline is loaded)."""
        client = self.redis.client()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            live = {k.decode().split(":")[-2] for k in client.scan_iter("storymotion:v1:worker:*")}
            if all(str(p.pid) in live for p in procs):
                return
            for p in procs:
                if p.poll() is not None:
                    raise RuntimeError(f"worker {p.pid} exited with {p.returncode}: {self.log(p)}")
            time.sleep(0.1)
        raise RuntimeError("workers not ready in time")

    def log(self, p: subprocess.Popen) -> str:
        if not p.log.closed:  # type: ignore[attr-defined]
            p.log.flush()  # type: ignore[attr-defined]
        return Path(p.log.name).read_text(errors="replace")[-30000:]  # type: ignore[attr-defined]

    def by_worker_id(self, worker_id: str) -> subprocess.Popen:
        pid = int(worker_id.split(":")[-2])
        return next(p for p in self.procs if p.pid == pid)

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
        for p in self.procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:  # pragma: no cover
                pass
            p.log.close()  # type: ignore[attr-defined]


@pytest.fixture
def workers(redis_server: RedisServer, tmp_path: Path) -> Iterator[Workers]:
    env = {
        "PYTHONPATH": str(ROOT),
        "STORYMOTION_REDIS_URL": redis_server.url,
        "STORYMOTION_WORKER_PIPELINE_FACTORY": "tests.jobs.factories:slow_fake_pipeline",
        "STORYMOTION_TEST_PICK_DELAY_S": "0.05",
        "STORYMOTION_JOB_TIMEOUT_S": "6",
        "STORYMOTION_WORKER_POLL_S": "0.05",
        "STORYMOTION_PROGRESS_INTERVAL_S": "0.1",
    }
    w = Workers(redis_server, tmp_path, env)
    try:
        yield w
    finally:
        w.stop_all()
        for i, p in enumerate(w.procs):  # shown by pytest when the test failed
            print(f"--- worker {i} (pid {p.pid}, rc {p.returncode}) ---\n{w.log(p)}")


@pytest.fixture
def gateway_env(redis_server: RedisServer, monkeypatch: pytest.MonkeyPatch) -> Callable[..., None]:
    """Environment of an in-process gateway on this Redis; call with extra STORYMOTION_* overrides."""

    def apply(**extra: str) -> None:
        monkeypatch.setenv("STORYMOTION_REDIS_URL", redis_server.url)
        monkeypatch.setenv("STORYMOTION_EVENTS_POLL_S", "0.05")
        for k, v in extra.items():
            monkeypatch.setenv(f"STORYMOTION_{k.upper()}", str(v))

    apply()
    return apply


def make_client(**overrides: object) -> httpx.AsyncClient:
    """An in-process gateway (fake stages) behind an httpx client; its settings come from the env."""
    from gateway.app import create_app
    from tests.gateway.fakes import fake_pipeline

    app = create_app(pipeline=fake_pipeline())
    headers = overrides.pop("headers", None)
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1",
                             headers=headers, timeout=30)  # type: ignore[arg-type]


def story(n: int) -> str:
    """n sentences: the fake scheduler makes 2 s of motion per sentence."""
    return " ".join(["He walks."] * n)


async def wait_for(client: httpx.AsyncClient, job_id: str, statuses: set[str], timeout: float = 30) -> dict:
    import asyncio

    deadline = time.monotonic() + timeout
    last: dict = {}
    while time.monotonic() < deadline:
        r = await client.get(f"/v1/jobs/{job_id}")
        last = r.json()
        if r.status_code == 200 and last["status"] in statuses:
            return last
        await asyncio.sleep(0.05)
    raise AssertionError(f"job {job_id} not in {statuses} after {timeout} s: {last}")


def spec_body(text: str = "He walks.", **kw: object) -> dict:
    """One JobSpec / GenerateRequest body on the fake stages' 'yard' scene."""
    return {"story": text, "scene_name": "yard", **kw}
