"""The LLM server's answers kept on disk, so a benchmark run with the LLM backend can be resumed.

A small LLM on one shared core takes seconds to a minute per prompt, so a benchmark of a few
hundred prompts outlives a session. `AnswerCache` is an httpx transport for the scheduler's
HTTP client: each POST's 200 answer is written to `directory` under the SHA-256 of its route
and body (the model, the messages, the schema, temperature 0: the same request gets the same
answer) as soon as it arrives, and a later request with that key is answered from the file.
The server's host and port are not in the key, so two processes against two servers share one
directory. `offline`: a request whose answer is not on disk fails as a connection error (the
scheduler then plans with the rules) and is counted in `missed`, which the benchmark uses to
leave such a prompt out of the score (not run) rather than score the rules' plan as the LLM's.
A request that timed out is kept too (as a timeout): a resumed run gives that prompt the same
outcome, the rules' plan with the LLM's failure named, instead of a second chance.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import httpx


class AnswerCache(httpx.BaseTransport):
    def __init__(self, directory: Path, offline: bool = False, inner: httpx.BaseTransport | None = None) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.offline = offline
        self.inner = inner or httpx.HTTPTransport()
        self.reused = 0  # answers read from disk
        self.fetched = 0  # answers asked of the server
        self.fetch_s = 0.0  # wall seconds the server took for them
        self.missed = 0  # offline: requests with no answer on disk
        self.timeouts = 0  # requests the server did not answer in time (kept as such)

    def key(self, request: httpx.Request) -> str:
        return hashlib.sha256(request.method.encode() + b" " + request.url.raw_path + b"\n"
                              + request.content).hexdigest()

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        if request.method != "POST":  # the context probe: cheap, and not an answer
            if self.offline:
                raise httpx.ConnectError("offline: only the cached LLM answers are used", request=request)
            return self.inner.handle_request(request)
        request.read()
        path = self.directory / f"{self.key(request)}.json"
        if path.exists():
            kept = json.loads(path.read_text(encoding="utf-8"))
            self.reused += 1
            if kept["status"] == "timeout":
                raise httpx.ReadTimeout("the LLM server timed out on this request (cached)", request=request)
            return httpx.Response(kept["status"], headers={"content-type": "application/json"},
                                  content=kept["body"].encode(), request=request)
        if self.offline:
            self.missed += 1
            raise httpx.ConnectError("this LLM answer is not in the cache (offline)", request=request)
        started = time.perf_counter()
        try:
            response = self.inner.handle_request(request)
            body = response.read()
        except httpx.TimeoutException:
            self.timeouts += 1
            self._keep(path, {"status": "timeout", "after_s": round(time.perf_counter() - started, 1)})
            raise
        finally:
            self.fetch_s += time.perf_counter() - started
            self.fetched += 1
        if response.status_code == 200:
            self._keep(path, {"status": 200, "body": body.decode("utf-8", "replace")})
        return httpx.Response(response.status_code, headers={"content-type": response.headers.get(
            "content-type", "application/json")}, content=body, request=request)

    @staticmethod
    def _keep(path: Path, record: dict) -> None:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")  # whole files only: another process may read it
        tmp.write_text(json.dumps(record), encoding="utf-8")
        os.replace(tmp, path)

    def close(self) -> None:
        self.inner.close()

    def summary(self) -> dict:
        return {"dir": str(self.directory), "offline": self.offline, "answers_reused": self.reused,
                "answers_fetched": self.fetched, "fetch_s": round(self.fetch_s, 1), "timeouts": self.timeouts,
                "missed": self.missed}
