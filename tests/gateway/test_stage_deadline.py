"""A hung stage is a 503 naming it within one deadline per request, not after
every retry's read timeout (3 x 30 s = 90 s before). Each stage in turn is a socket that
accepts connections and never answers; the others are the fakes in process."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.pipeline.http import HttpBlender, HttpRetrieval, HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db


@contextmanager
def hung_server() -> Iterator[str]:
    """Accepts connections, reads what comes, never answers."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(64)
    srv.settimeout(0.2)
    held: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except TimeoutError:
                continue
            held.append(conn)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield f"http://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        t.join(2)
        for c in held:
            c.close()
        srv.close()


SETTINGS = dict(read_timeout_s=3.0, connect_timeout_s=3.0, retries=2, retry_backoff_s=0.1, stage_deadline_s=1.5)


def pipeline_with_hung(stage: str, url: str) -> Pipeline:
    s = GatewaySettings(**SETTINGS)
    stages = Stages(
        HttpScheduler(url, s) if stage == "scheduler" else InProcessScheduler(FakeScheduler()),
        HttpRetrieval(url, s) if stage == "retrieval" else InProcessRetrieval(FakeMatcher()),
        HttpBlender(url, s) if stage == "blender" else InProcessBlender(FakeBlender()),
    )
    return Pipeline(stages, fake_db(), s, SceneStore({"yard": SCENE}))


@pytest.mark.parametrize("stage", ["scheduler", "retrieval", "blender"])
def test_a_hung_stage_is_a_503_within_the_request_deadline(stage: str) -> None:
    with hung_server() as url:
        pipeline = pipeline_with_hung(stage, url)
        with TestClient(create_app(pipeline.settings, pipeline=pipeline)) as c:
            t0 = time.monotonic()
            r = c.post("/v1/generate", json={"story": "Walk. Walk on.", "scene_name": "yard"})
            elapsed = time.monotonic() - t0
        pipeline.stages.close()
    assert r.status_code == 503, r.text
    assert stage in r.json()["error"]["message"] and "Retry-After" in r.headers
    # one deadline (1.5 s) for the whole request, not 3 attempts x 3 s read timeouts (9 s); the
    # margin is for a loaded machine
    assert elapsed < 6.0, elapsed


def test_the_deadline_is_for_the_start_only_not_the_stream() -> None:
    """Frames may take longer than the deadline in total: it bounds the wait for the first byte."""
    s = GatewaySettings(stage_deadline_s=0.5)
    stages = Stages(InProcessScheduler(FakeScheduler()), InProcessRetrieval(FakeMatcher(delay_s=0.2)),
                    InProcessBlender(FakeBlender()))
    pipeline = Pipeline(stages, fake_db(), s, SceneStore({"yard": SCENE}))
    with TestClient(create_app(s, pipeline=pipeline)) as c:
        r = c.post("/v1/generate", json={"story": "Walk. " * 6, "scene_name": "yard"})  # 1.2 s of picks
    assert r.status_code == 200 and r.text.strip().splitlines()[-1].startswith('{"type":"done"')


HUNG_HOST = "hung-resolver.invalid"


@pytest.fixture
def hanging_resolver(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """socket.getaddrinfo blocks for HUNG_HOST (as Docker's DNS did for a killed container's
    name) until the test ends; every other name resolves as usual. Yields the hosts asked for."""
    real = socket.getaddrinfo
    release = threading.Event()
    asked: list[str] = []

    def getaddrinfo(host, *args, **kwargs):  # type: ignore[no-untyped-def]
        if host == HUNG_HOST:
            asked.append(host)
            release.wait(30)
            raise socket.gaierror(socket.EAI_AGAIN, "resolver gave up")
        return real(host, *args, **kwargs)

    monkeypatch.setattr(socket, "getaddrinfo", getaddrinfo)
    yield asked
    release.set()


@pytest.mark.parametrize("stage", ["scheduler", "retrieval", "blender"])
def test_a_stage_whose_name_does_not_resolve_is_a_503_within_its_connect_timeout(
    stage: str, hanging_resolver: list[str]
) -> None:
    """Resolving the host name counts against the connect timeout (gateway.pipeline.resolve):
    it used to block outside every timeout, so the 503 came after the whole deadline."""
    s = GatewaySettings(read_timeout_s=3.0, connect_timeout_s=0.5, retries=2, retry_backoff_s=0.1,
                        stage_deadline_s=10.0)
    url = f"http://{HUNG_HOST}:8003"
    stages = Stages(
        HttpScheduler(url, s) if stage == "scheduler" else InProcessScheduler(FakeScheduler()),
        HttpRetrieval(url, s) if stage == "retrieval" else InProcessRetrieval(FakeMatcher()),
        HttpBlender(url, s) if stage == "blender" else InProcessBlender(FakeBlender()),
    )
    pipeline = Pipeline(stages, fake_db(), s, SceneStore({"yard": SCENE}))
    with TestClient(create_app(s, pipeline=pipeline)) as c:
        t0 = time.monotonic()
        r = c.post("/v1/generate", json={"story": "Walk. Walk on.", "scene_name": "yard"})
        elapsed = time.monotonic() - t0
    pipeline.stages.close()
    assert r.status_code == 503, r.text
    message = r.json()["error"]["message"]
    # what to check, not the resolver's own text (that is logged: it may name internal hosts)
    assert stage in message and "did not resolve in time" in message and "Retry-After" in r.headers
    assert f"STORYMOTION_{stage.upper()}_URL" in message and HUNG_HOST not in message, message
    # one connect timeout (0.5 s) and the retries' back-off (0.1 + 0.2 s): the retries find the
    # lookup overdue and do not wait again; nowhere near the 10 s deadline
    assert elapsed < 2.5, elapsed
    assert hanging_resolver == [HUNG_HOST]  # one lookup in flight, whatever the retries
