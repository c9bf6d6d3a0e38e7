"""Host-name resolution within the connect timeout, for the HTTP stage clients.

`socket.getaddrinfo` takes no timeout and blocks in the C library, outside every HTTP and
WebSocket timeout: with the blender container killed, resolving its name on Docker's DNS held
the gateway's 503 for the whole request deadline (20 s). Here the lookup runs in a worker
thread and the caller waits at most its connect timeout (already cut to the request's
deadline); the connect gets what is left of it. One lookup per host is in flight: a resolver
that hangs holds one thread, not one per request, and a caller that finds it overdue fails at
once instead of waiting again (the clients' retries do not multiply the wait). When a lookup
does not come in time, the host's last good answer is used (a DNS hiccup in front of a live
stage); an answer that the name does not exist is final.
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading
import time
from collections.abc import Iterable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

import httpcore
import httpx
from httpcore._backends.sync import SyncStream  # httpcore's own stream, over our socket

log = logging.getLogger("storymotion.gateway.resolve")
Address = tuple[Any, Any, int, str, Any]  # (family, type, proto, canonname, sockaddr) of getaddrinfo


class ResolveTimeout(TimeoutError):
    """No answer from the resolver within the connect timeout, and no earlier good answer."""


class Resolver:
    """getaddrinfo with a timeout (thread-safe; one per stage client)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._inflight: dict[tuple[str, int], tuple[float, Future[list[Address]]]] = {}
        self._last_good: dict[tuple[str, int], list[Address]] = {}

    def resolve(self, host: str, port: int, timeout: float) -> list[Address]:
        """The TCP addresses of (host, port), waiting at most `timeout` seconds for the resolver."""
        try:
            ipaddress.ip_address(host)
        except ValueError:
            pass
        else:  # a literal address: no lookup that could hang
            return _tcp_addresses(host, port)
        key = (host, port)
        now = time.monotonic()
        with self._lock:
            started, future = self._inflight.get(key, (now, None))
            if future is None:
                future = Future()
                self._inflight[key] = (now, future)
                threading.Thread(target=self._lookup, args=(key, future), name=f"resolve-{host}", daemon=True).start()
        try:
            # A lookup someone else started counts from its start: an overdue one is not waited on again.
            addresses = future.result(timeout=max(0.0, started + timeout - now))
        except FutureTimeout:
            with self._lock:
                fallback = self._last_good.get(key)
            if fallback is None:
                raise ResolveTimeout(f"resolving {host} took longer than {timeout:g} s") from None
            log.warning("resolving %s took longer than %g s: using its last address", host, timeout)
            return fallback
        with self._lock:
            self._last_good[key] = addresses
        return addresses

    def _lookup(self, key: tuple[str, int], future: Future[list[Address]]) -> None:
        try:
            addresses: list[Address] | None = _tcp_addresses(*key)
            error: BaseException | None = None
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting callers
            addresses, error = None, exc
        with self._lock:  # out of flight before anyone sees the answer: the next call asks afresh
            self._inflight.pop(key, None)
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(addresses or [])

    def connect(self, host: str, port: int, timeout: float) -> socket.socket:
        """A TCP socket connected to (host, port) within `timeout` seconds, resolution included
        (like socket.create_connection: each address in turn, the last error raised)."""
        end = time.monotonic() + timeout
        error: OSError | None = None
        for family, type_, proto, _, sockaddr in self.resolve(host, port, timeout):
            left = end - time.monotonic()
            if left <= 0:
                break
            sock = socket.socket(family, type_, proto)
            try:
                sock.settimeout(left)
                sock.connect(sockaddr)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                return sock
            except OSError as exc:
                sock.close()
                error = exc
        if error is not None:
            raise error
        raise TimeoutError(f"connecting to {host}:{port} took longer than {timeout:g} s")


def _tcp_addresses(host: str, port: int) -> list[Address]:
    return socket.getaddrinfo(host, port, 0, socket.SOCK_STREAM)


class _Backend(httpcore.SyncBackend):
    """httpcore's socket backend, resolving through a Resolver within the connect timeout."""

    def __init__(self, resolver: Resolver) -> None:
        self.resolver = resolver

    def connect_tcp(self, host: str, port: int, timeout: float | None = None, local_address: str | None = None,
                    socket_options: Iterable[httpcore.SOCKET_OPTION] | None = None) -> httpcore.NetworkStream:
        if local_address is not None or timeout is None:
            return super().connect_tcp(host, port, timeout, local_address, socket_options)
        try:
            sock = self.resolver.connect(host, port, timeout)
        except TimeoutError as exc:  # socket.timeout is TimeoutError too
            raise httpcore.ConnectTimeout(str(exc) or f"connecting to {host}:{port} timed out") from exc
        except OSError as exc:
            raise httpcore.ConnectError(str(exc)) from exc
        for option in socket_options or ():
            sock.setsockopt(*option)
        return SyncStream(sock)


def resolving_transport(resolver: Resolver) -> httpx.HTTPTransport:
    """httpx's default transport, its connections opened through `resolver`."""
    transport = httpx.HTTPTransport()
    # httpx takes no network backend; the pool it wraps (httpcore's) does.
    transport._pool = httpcore.ConnectionPool(
        ssl_context=httpx.create_ssl_context(), max_connections=100, max_keepalive_connections=20,
        keepalive_expiry=5.0, network_backend=_Backend(resolver))
    return transport
