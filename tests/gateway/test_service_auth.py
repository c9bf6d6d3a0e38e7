"""Stage services are not open to the network: they bind loopback by
default, refuse another address without a shared service token (STORYMOTION_SERVICE_TOKEN),
and with one answer 401 to callers without it; the gateway's stage clients send it.
`scripts/up.sh` adopts a Redis on its port only if it is persistent (AOF, fsync always)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import redis as redis_sync
from fastapi.testclient import TestClient

from gateway.errors import StageFailed
from gateway.pipeline.http import HttpScheduler
from gateway.settings import GatewaySettings
from runtime.localnet import InsecureBind, free_port
from runtime.service_auth import ServiceTokenMiddleware, check_service_bind
from tests.gateway.fakes import SCENE
from tests.gateway.servers import serve

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "stage-token-0123456789abcdef0123456789"


def test_stage_services_bind_loopback_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    from services.blender.settings import BlenderSettings
    from services.retrieval.settings import RetrievalSettings
    from services.scheduler.settings import SchedulerSettings

    for var in ("BLENDER", "RETRIEVAL", "SCHEDULER"):
        monkeypatch.delenv(f"STORYMOTION_{var}_HOST", raising=False)
    assert BlenderSettings().blender_host == "127.0.0.1"
    assert RetrievalSettings().retrieval_host == "127.0.0.1"
    assert SchedulerSettings().scheduler_host == "127.0.0.1"


def test_a_public_bind_needs_a_service_token() -> None:
    with pytest.raises(InsecureBind, match="STORYMOTION_SERVICE_TOKEN"):
        check_service_bind("blender", "0.0.0.0", None)
    with pytest.raises(InsecureBind):
        check_service_bind("scheduler", "10.1.2.3", None)
    with pytest.raises(InsecureBind, match="at least"):
        check_service_bind("blender", "0.0.0.0", "short")
    check_service_bind("blender", "127.0.0.1", None)
    check_service_bind("blender", "0.0.0.0", TOKEN)


def test_the_service_command_refuses_a_public_bind_without_a_token() -> None:
    env = {k: v for k, v in os.environ.items() if k != "STORYMOTION_SERVICE_TOKEN"}
    r = subprocess.run([sys.executable, "-m", "storymotion.cli", "service", "scheduler", "--host", "0.0.0.0",
                        "--port", str(free_port())], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "STORYMOTION_SERVICE_TOKEN" in r.stderr, r.stderr[-2000:]


def test_a_stage_with_a_token_refuses_callers_without_it_and_the_gateway_sends_it() -> None:
    from services.scheduler.app import create_app

    app = ServiceTokenMiddleware(create_app(), TOKEN)
    with TestClient(app) as c:
        assert c.get("/healthz").status_code == 200 and c.get("/readyz").status_code == 200  # probes stay open
        r = c.post("/v1/plan", json={"story": "He walks to the gate.", "scene": SCENE.model_dump(mode="json")})
        assert r.status_code == 401 and r.json()["error"]["type"] == "unauthorized", r.text
        r = c.post("/v1/plan", json={"story": "x", "scene": {}}, headers={"Authorization": "Bearer wrong-token"})
        assert r.status_code == 401
        assert c.get("/openapi.json").status_code == 401
    with serve(app) as url:
        scheduler = HttpScheduler(url, GatewaySettings(service_token=TOKEN))
        plan = scheduler.plan("He walks to the gate.", SCENE, "rules", None)
        assert plan.segments
        # a gateway without the token: a 502 naming the stage and the token, not the caller's 401
        with pytest.raises(StageFailed, match="scheduler.*service token"):
            HttpScheduler(url, GatewaySettings(service_token=None)).plan("He walks to the gate.", SCENE, "rules", None)


def test_the_blender_websocket_needs_the_token_too() -> None:
    from starlette.websockets import WebSocketDisconnect

    from services.blender.app import create_app

    with TestClient(ServiceTokenMiddleware(create_app(blender=object()), TOKEN)) as c:  # type: ignore[arg-type]
        with pytest.raises(WebSocketDisconnect) as refused:
            with c.websocket_connect("/v1/blend/stream") as ws:
                ws.receive_text()
        assert refused.value.code == 1008


@pytest.mark.skipif(shutil.which("redis-server") is None, reason="redis-server is not installed")
def test_up_adopts_only_a_persistent_redis(tmp_path: Path) -> None:
    port = free_port(6400)
    volatile = subprocess.Popen(["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--save", "",
                                 "--appendonly", "no", "--dir", str(tmp_path)], stdout=subprocess.DEVNULL)
    try:
        client = redis_sync.Redis(port=port)
        for _ in range(100):
            try:
                client.ping()
                break
            except redis_sync.ConnectionError:
                time.sleep(0.05)
        env = {**os.environ, "STORYMOTION_REDIS_PORT": str(port), "RUN": str(tmp_path / "run")}
        r = subprocess.run(["bash", "scripts/redis-up.sh"], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=60)
        assert r.returncode != 0 and "appendonly" in r.stderr, r.stdout + r.stderr
    finally:
        volatile.kill()
        volatile.wait(5)
    # nothing on the port: ours starts, with AOF and fsync on every write (what the README promises)
    r = subprocess.run(["bash", "scripts/redis-up.sh"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    try:
        assert r.returncode == 0, r.stdout + r.stderr
        config = {**client.config_get("appendonly"), **client.config_get("appendfsync")}
        assert config == {"appendonly": "yes", "appendfsync": "always"}, config
        again = subprocess.run(["bash", "scripts/redis-up.sh"], cwd=ROOT, env=env, capture_output=True, text=True,
                               timeout=60)
        assert again.returncode == 0 and "already running" in again.stdout, again.stdout + again.stderr
    finally:
        client.shutdown(nosave=True)
