"""gateway.pipeline.resolve: host-name resolution within the connect timeout.

The resolver is socket.getaddrinfo, monkeypatched: one that hangs (as Docker's DNS did for a
killed container's name), one that answers, one that says the name does not exist."""

from __future__ import annotations

import socket
import threading
import time

import httpx
import pytest

from gateway.pipeline.resolve import Resolver, ResolveTimeout, resolving_transport

LOCAL = [(socket.AF_INET, socket.SOCK_STREAM, 6, "", ("127.0.0.1", 0))]


class FakeDns:
    """getaddrinfo for `host`: answers LOCAL (with the asked port), hangs, or fails; counts lookups."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch, host: str = "stage.test"):
        self.host, self.mode, self.calls = host, "answer", 0
        self.release = threading.Event()
        real = socket.getaddrinfo

        def getaddrinfo(h, port, *args, **kwargs):  # type: ignore[no-untyped-def]
            if h != self.host:
                return real(h, port, *args, **kwargs)
            self.calls += 1
            if self.mode == "hang":
                self.release.wait(30)
            if self.mode in ("hang", "missing"):
                raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")
            return [(*a[:4], ("127.0.0.1", port)) for a in LOCAL]

        monkeypatch.setattr(socket, "getaddrinfo", getaddrinfo)


@pytest.fixture
def dns(monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    fake = FakeDns(monkeypatch)
    yield fake
    fake.release.set()


def test_a_hanging_lookup_times_out_and_an_overdue_one_is_not_waited_on_again(dns: FakeDns) -> None:
    dns.mode = "hang"
    r = Resolver()
    t0 = time.monotonic()
    with pytest.raises(ResolveTimeout, match="stage.test"):
        r.resolve(dns.host, 80, 0.3)
    first = time.monotonic() - t0
    t1 = time.monotonic()
    with pytest.raises(ResolveTimeout):
        r.resolve(dns.host, 80, 0.3)  # the same lookup, still in flight and overdue
    again = time.monotonic() - t1
    assert 0.25 < first < 2.0, first
    assert again < 0.1, again
    assert dns.calls == 1  # one thread in the hung resolver, not one per call


def test_the_last_good_answer_stands_in_when_a_lookup_hangs(dns: FakeDns) -> None:
    r = Resolver()
    assert r.resolve(dns.host, 8003, 0.5)[0][4] == ("127.0.0.1", 8003)
    dns.mode = "hang"
    t0 = time.monotonic()
    assert r.resolve(dns.host, 8003, 0.3)[0][4] == ("127.0.0.1", 8003)
    assert time.monotonic() - t0 < 2.0


def test_a_name_that_does_not_exist_is_an_error_not_a_fallback(dns: FakeDns) -> None:
    r = Resolver()
    r.resolve(dns.host, 80, 0.5)
    dns.mode = "missing"
    with pytest.raises(socket.gaierror):
        r.resolve(dns.host, 80, 0.5)


def test_a_literal_address_is_not_looked_up_in_a_worker(dns: FakeDns, monkeypatch: pytest.MonkeyPatch) -> None:
    threads: list[str] = []
    real = socket.getaddrinfo

    def getaddrinfo(*args, **kwargs):  # type: ignore[no-untyped-def]
        threads.append(threading.current_thread().name)
        return real(*args, **kwargs)

    monkeypatch.setattr(socket, "getaddrinfo", getaddrinfo)
    assert Resolver().resolve("127.0.0.1", 9, 0.2)[0][4] == ("127.0.0.1", 9)
    assert threads == [threading.current_thread().name]


def test_httpx_through_the_transport_resolves_within_the_connect_timeout(dns: FakeDns) -> None:
    """A live server behind the fake name is reached; with the resolver hung, the connect
    timeout (not the read timeout, not forever) ends the request as httpx.ConnectTimeout."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]

    def serve() -> None:
        conn, _ = srv.accept()
        conn.recv(65536)
        conn.sendall(b"HTTP/1.1 200 OK\r\ncontent-length: 2\r\nconnection: close\r\n\r\nok")
        conn.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    with httpx.Client(transport=resolving_transport(Resolver()), timeout=httpx.Timeout(10.0, connect=0.4)) as c:
        assert c.get(f"http://{dns.host}:{port}/").text == "ok"
    t.join(2)
    srv.close()
    dns.mode = "hang"
    with httpx.Client(transport=resolving_transport(Resolver()), timeout=httpx.Timeout(10.0, connect=0.4)) as c:
        t0 = time.monotonic()
        with pytest.raises(httpx.ConnectTimeout, match="stage.test"):
            c.get(f"http://{dns.host}:{port}/")
        assert time.monotonic() - t0 < 2.0
