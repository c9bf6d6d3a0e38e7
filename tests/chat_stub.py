"""The plumbing of the local stand-ins for a remote chat API (an OpenAI-compatible or Ollama
server elsewhere): a server on a free loopback port and a handler that reads and writes JSON.
Each test module keeps only what its stand-in answers."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, HTTPServer, ThreadingHTTPServer
from typing import TypeVar

S = TypeVar("S", bound=HTTPServer)


class ChatServer(ThreadingHTTPServer):
    """A server on 127.0.0.1 at a free port; `url` is its OpenAI-style base URL."""

    daemon_threads = True

    def __init__(self, handler: type[BaseHTTPRequestHandler]) -> None:
        super().__init__(("127.0.0.1", 0), handler)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/v1"


class JsonHandler(BaseHTTPRequestHandler):
    """Quiet; `read_json()` the request body, `_send()` a JSON answer (a client that gave up, as
    a timeout test's does, is not an error)."""

    def log_message(self, *args) -> None:
        pass

    def read_json(self) -> dict:
        return json.loads(self.rfile.read(int(self.headers["Content-Length"])))

    def _send(self, status: int, payload: dict) -> None:
        data = json.dumps(payload).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        try:
            self.end_headers()
            self.wfile.write(data)
        except OSError:
            pass


@contextmanager
def running(server: S) -> Iterator[S]:
    """`server` answering on a thread of its own until the block ends, then shut down and closed."""
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()
