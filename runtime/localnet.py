"""Loopback: the bind rule every server keeps, and ports for the local processes that tests,
benchmarks and `make up` start."""

from __future__ import annotations

import ipaddress
import socket


def is_loopback(host: str | None) -> bool:
    """True for a loopback address or name (the gateway's and the stage services' bind rule)."""
    if host is None:
        return False
    if host in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class InsecureBind(RuntimeError):
    """A server asked to serve a non-loopback address without the credentials it checks."""


def check_bind(host: str, *, credentials: bool, refusal: str) -> None:
    """The bind rule of the gateway (API keys) and the stage services (the service token): a
    server that checks no credentials serves on loopback only. `refusal` says what to set."""
    if not credentials and not is_loopback(host):
        raise InsecureBind(refusal)


def host_header_is_loopback(value: str | None) -> bool:
    """True when an HTTP Host header names a loopback host (`localhost:8000`, `127.0.0.1`,
    `[::1]:8001`). A server that runs open on loopback answers only those: a page on another
    site whose name resolves to 127.0.0.1 (DNS rebinding) sends its own name as the Host."""
    if not value:
        return False
    host = value.strip()
    if host.startswith("["):  # [v6]:port
        host = host[1:host.find("]")] if "]" in host else host
    elif host.count(":") == 1:
        host = host.rsplit(":", 1)[0]
    return is_loopback(host.rstrip(".").lower())


def free_port(start: int | None = None, tries: int = 500) -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now.

    start=None lets the kernel choose one; otherwise the first free port from `start` up, for
    servers whose port should be recognisable (Redis from 6390, as the tests document).
    """
    candidates = [0] if start is None else range(start, start + tries)
    for port in candidates:
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return int(s.getsockname()[1])
    raise RuntimeError(f"no free port in {start}..{start + tries - 1}" if start else "no free port")
