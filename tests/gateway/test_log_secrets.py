"""API keys never reach the logs: the web player sends its key as
`/v1/stream?api_key=...` (browsers cannot set WebSocket headers), and uvicorn logs every path
with its query. A real uvicorn process, its own logging, its log read back."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
from websockets.sync.client import connect

from gateway.security.keys import hash_key
from runtime.localnet import free_port

ROOT = Path(__file__).resolve().parents[2]
KEY = "storymotion_secret_key_for_the_log_test_0123"


def test_the_access_log_never_holds_an_api_key(tmp_path: Path) -> None:
    port = free_port(8790)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "STORYMOTION_API_KEYS": f"player={KEY}",
           "STORYMOTION_TEST_PICK_DELAY_S": "0"}
    env.pop("STORYMOTION_REDIS_URL", None)
    log = tmp_path / "gateway.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "tests.jobs.apps:fake_app", "--factory", "--host", "127.0.0.1",
             "--port", str(port), "--log-level", "info"], cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
        try:
            base = f"http://127.0.0.1:{port}"
            deadline = time.monotonic() + 30
            while True:
                try:
                    if httpx.get(base + "/healthz", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline and proc.poll() is None, log.read_text()
                time.sleep(0.1)
            with connect(f"ws://127.0.0.1:{port}/v1/stream?api_key={KEY}", open_timeout=5) as ws:
                ws.send('{"story": "He walks.", "scene_name": "yard"}')
                assert '"type":"plan"' in ws.recv(timeout=10)
            # a key in any query string, on any route (refused on HTTP, but logged all the same)
            httpx.get(f"{base}/v1/scenes?api_key={KEY}&x=1", timeout=5)
            httpx.get(f"{base}/v1/scenes", headers={"Authorization": f"Bearer {KEY}"}, timeout=5)
            time.sleep(0.3)
        finally:
            proc.terminate()
            proc.wait(10)
    text = log.read_text()
    assert "/v1/stream" in text and "/v1/scenes" in text, text  # the access log is on
    assert KEY not in text, text
    assert KEY[:12] not in text and hash_key(KEY) not in text
    assert '"WebSocket /v1/stream?api_key=[redacted]"' in text, text
    assert '"GET /v1/scenes?api_key=[redacted]&x=1 HTTP/1.1" 401' in text, text
    assert "Logging error" not in text, text
