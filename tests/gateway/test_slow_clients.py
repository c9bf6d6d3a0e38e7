"""Slow clients cannot hold the gateway: headers and bodies have deadlines
and the connections served at once are bounded. The real server (runtime.httpserver, what
`storymotion serve` runs) on the fake stages, probed with raw sockets; every probe is bounded."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import pytest
import uvicorn

from gateway.app import create_app
from gateway.settings import GatewaySettings
from runtime.httpserver import server_config
from runtime.localnet import free_port
from runtime.server_limits import ServerLimits
from tests.gateway.fakes import fake_pipeline


@contextmanager
def gateway(limits: ServerLimits) -> Iterator[tuple[str, int]]:
    port = free_port()
    app = create_app(GatewaySettings(), pipeline=fake_pipeline())
    server = uvicorn.Server(server_config(app, "127.0.0.1", port, limits, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive()
        time.sleep(0.05)
    try:
        yield "127.0.0.1", port
    finally:
        server.should_exit = True
        thread.join(10)


def _slow(addr: tuple[str, int], data: bytes) -> socket.socket:
    s = socket.create_connection(addr, timeout=5)
    s.sendall(data)
    return s


def _closed_within(s: socket.socket, seconds: float) -> tuple[bool, bytes]:
    """(the server closed it within `seconds`, what it sent first)."""
    s.settimeout(seconds)
    got = b""
    try:
        while True:
            chunk = s.recv(4096)
            if not chunk:
                return True, got
            got += chunk
    except TimeoutError:
        return False, got
    except ConnectionResetError:
        return True, got
    finally:
        s.close()


@pytest.mark.parametrize("what", ["headers", "body"])
def test_slow_clients_are_cut_off_and_others_are_served(what: str) -> None:
    limits = ServerLimits(header_timeout_s=1.0, body_timeout_s=1.0, max_connections=64, keep_alive_s=5.0)
    partial = (b"POST /v1/generate HTTP/1.1\r\nHost: [::1]\r\nContent-Type: application/json\r\n" if what == "headers"
               else b"POST /v1/generate HTTP/1.1\r\nHost: [::1]\r\nContent-Type: application/json\r\n"
                    b"Content-Length: 1000\r\n\r\n{\"story\": ")
    with gateway(limits) as addr:
        t0 = time.monotonic()
        slow = [_slow(addr, partial) for _ in range(10)]
        r = httpx.post(f"http://{addr[0]}:{addr[1]}/v1/generate", json={"story": "Walk.", "scene_name": "yard"},
                       timeout=5)
        assert r.status_code == 200  # served while ten slow clients wait
        results = [_closed_within(s, 3.0) for s in slow]
        elapsed = time.monotonic() - t0
    assert all(closed for closed, _ in results), results
    assert elapsed < 4.5, elapsed
    if what == "body":  # the body deadline answers 408 in the envelope before closing
        first = results[0][1]
        assert first.startswith(b"HTTP/1.1 408") and b'"type":"request_timeout"' in first, first


def test_connections_are_bounded() -> None:
    limits = ServerLimits(header_timeout_s=2.0, body_timeout_s=2.0, max_connections=4, keep_alive_s=5.0)
    with gateway(limits) as addr:
        idle = [_slow(addr, b"GET /healthz HTTP/1.1\r\n") for _ in range(4)]
        time.sleep(0.2)
        r = httpx.get(f"http://{addr[0]}:{addr[1]}/healthz", timeout=5)
        assert r.status_code == 503
        for s in idle:
            assert _closed_within(s, 4.0)[0]
        assert httpx.get(f"http://{addr[0]}:{addr[1]}/healthz", timeout=5).status_code == 200


def test_serve_uses_the_settings() -> None:
    s = GatewaySettings(header_timeout_s=7, body_timeout_s=9, max_connections=11, keep_alive_s=3)
    limits = ServerLimits.from_settings(s)
    config = server_config(object(), "127.0.0.1", 1, limits)
    assert (config.limit_concurrency, config.timeout_keep_alive) == (11, 3)
    assert config.http.header_timeout_s == 7 and config.http.body_timeout_s == 9  # type: ignore[union-attr]
