"""The security layer in front of every /v1 route (pure ASGI, so streaming is untouched).

For each HTTP request or WebSocket under /v1/: the API key (`Authorization: Bearer KEY` or
`X-API-Key: KEY`; WebSockets may also pass `?api_key=KEY`, browsers cannot set headers) ->
401 when missing or unknown; the key's token bucket -> 429 + Retry-After; the body size
(Content-Length, or counted while read) -> 413; for streaming generations (POST /v1/generate,
WS /v1/stream) a concurrency lease -> 429 + Retry-After, released when the stream ends.
Health (/healthz, /readyz), the API docs and the web player's static files are public.
Error bodies come from gateway.errors (the one error envelope).
"""

from __future__ import annotations

import logging
import re

from redis.exceptions import RedisError
from starlette.datastructures import Headers, QueryParams
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from gateway.errors import GatewayError, StageUnavailable, error_body, error_response
from gateway.jobs.connection import RedisProvider
from gateway.security.keys import OPEN_KEY_ID, KeyRing, Principal
from gateway.security.ratelimit import RateLimiter
from gateway.security.settings import SecuritySettings
from proto.v1.gateway import ErrorMessage
from runtime.localnet import host_header_is_loopback, is_loopback

log = logging.getLogger("storymotion.gateway.security")

# Streams that hold one of their key's max_streams_per_key slots while open: every kind
# (generations over HTTP and WebSocket, a job's SSE progress), so that one key cannot take the
# server's connections with any of them.
STREAM_ROUTES = {("POST", "/v1/generate"), ("WS", "/v1/stream")}
_JOB_EVENTS = re.compile(r"^/v1/jobs/[^/]+/events$")


def is_stream(method: str, path: str) -> bool:
    return (method, path) in STREAM_ROUTES or (method == "GET" and _JOB_EVENTS.match(path) is not None)


def protected(path: str) -> bool:
    return path == "/v1" or path.startswith("/v1/")


class SecurityMiddleware:
    def __init__(self, app: ASGIApp, keyring: KeyRing, settings: SecuritySettings, redis: RedisProvider,
                 retry_after_s: int = 5) -> None:
        self.app = app
        self.keyring = keyring
        self.settings = settings
        self.redis = redis
        self.retry_after_s = retry_after_s
        self._limiter: RateLimiter | None = None
        if not redis.configured:
            log.warning("no STORYMOTION_REDIS_URL: per-key rate and concurrency limits are off")

    async def limiter(self) -> RateLimiter | None:
        if not self.redis.configured:
            return None
        if self._limiter is None:
            s = self.settings
            self._limiter = RateLimiter(await self.redis.get(), s.rate_per_s, s.rate_burst, s.max_streams_per_key,
                                        s.stream_lease_s)
        return self._limiter

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket") or not protected(scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        try:
            who = self.authenticate(scope)
            scope.setdefault("state", {})["principal"] = who
            limiter = await self.limiter()
            scope["state"]["rate_limiter"] = limiter  # a batch of jobs is charged per story (routes/jobs)
            if limiter is not None:
                decision = await self._redis(limiter.hit(who.key_id))
                if not decision.allowed:
                    raise Limited(f"rate limit of this API key reached ({self.settings.rate_per_s:g} requests/s, "
                                  f"burst {self.settings.rate_burst}); retry in {decision.retry_after_s} s",
                                  "rate_limited", decision.retry_after_s)
            if kind == "http":
                _method_allowed(scope)
                receive = await self.limit_body(scope, receive)
            route = ("WS" if kind == "websocket" else scope.get("method", "GET"), scope["path"].rstrip("/"))
            lease = None
            if limiter is not None and is_stream(*route):
                lease = await self._redis(limiter.acquire_stream(who.key_id))
                if lease is None:
                    raise Limited(f"this API key has {self.settings.max_streams_per_key} streams open (generations "
                                  "and job events), its limit; retry when one ends", "too_many_streams", 2)
        except Denied as exc:
            await self.deny(scope, receive, send, exc)
            return
        try:
            await self.app(scope, receive, send)
        finally:
            if lease is not None and limiter is not None:
                try:
                    await limiter.release_stream(who.key_id, lease)
                except RedisError:  # it expires by itself (stream_lease_s)
                    log.warning("could not release a stream lease of %s", who.name)

    def authenticate(self, scope: Scope) -> Principal:
        if self.keyring.empty:
            client = (scope.get("client") or (None,))[0]
            if client is not None and _is_ip(client) and not is_loopback(client):
                raise Denied(GatewayError("this gateway has no API keys and serves loopback clients only",
                                          status=403, type="forbidden"))
            if client is not None and _is_ip(client) and not host_header_is_loopback(Headers(scope=scope).get("host")):
                # DNS rebinding: a web page's name resolved to 127.0.0.1 reaches an open gateway
                raise Denied(GatewayError("this gateway has no API keys and answers requests for a loopback host "
                                          "name only (Host: localhost or 127.0.0.1)", field="Host", status=403,
                                          type="forbidden"))
            return Principal(key_id=OPEN_KEY_ID, name="open")
        headers = Headers(scope=scope)
        raw = None
        auth = headers.get("authorization", "")
        if auth[:7].lower() == "bearer ":
            raw = auth[7:].strip()
        raw = raw or headers.get("x-api-key")
        if raw is None and scope["type"] == "websocket":
            raw = QueryParams(scope.get("query_string", b"").decode("latin-1")).get("api_key")
        if not raw:
            raise Denied(GatewayError("an API key is required: send `Authorization: Bearer <key>` or `X-API-Key`",
                                      field="Authorization", status=401, type="unauthorized"),
                         {"WWW-Authenticate": 'Bearer realm="storymotion"'})
        who = self.keyring.lookup(raw)
        if who is None:
            raise Denied(GatewayError("unknown API key", field="Authorization", status=401, type="unauthorized"),
                         {"WWW-Authenticate": 'Bearer realm="storymotion", error="invalid_token"'})
        return who

    async def limit_body(self, scope: Scope, receive: Receive) -> Receive:
        """Read the body up to the limit (413 beyond it) and hand the app a replay of it."""
        limit = self.settings.max_request_bytes
        length = Headers(scope=scope).get("content-length")
        too_big = Denied(GatewayError(f"the request body is larger than {limit} bytes", status=413,
                                      type="request_too_large"))
        if length is not None:
            try:
                if int(length) > limit:
                    raise too_big
            except ValueError:
                raise Denied(GatewayError("bad Content-Length", status=400, type="bad_request")) from None
        if scope.get("method") in ("GET", "HEAD", "OPTIONS", "DELETE") and length in (None, "0"):
            return receive
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return _replay_one(message)  # a disconnect: pass it on
            body = message.get("body", b"")
            size += len(body)
            if size > limit:
                raise too_big
            chunks.append(body)
            if not message.get("more_body", False):
                break
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        return replay

    async def _redis(self, awaitable):  # noqa: ANN001, ANN202
        try:
            return await awaitable
        except RedisError as exc:
            raise Denied(StageUnavailable("redis", f"the rate limiter is unreachable ({type(exc).__name__})",
                                          self.retry_after_s)) from exc

    async def deny(self, scope: Scope, receive: Receive, send: Send, exc: Denied) -> None:
        if scope["type"] == "websocket":
            # A browser cannot read why a handshake was refused (it sees code 1006, no reason), so
            # accept, send the error in-band as the stream's "error" message, then close:
            # 1013 (try again later) for 429/503, else 1008 (policy violation). (web player)
            message = await receive()
            if message.get("type") != "websocket.connect":
                return
            await send({"type": "websocket.accept"})
            _, body, _ = error_body(exc.error)
            await send({"type": "websocket.send", "text": ErrorMessage(error=body).model_dump_json()})
            code = 1013 if exc.error.status in (429, 503) else 1008
            await send({"type": "websocket.close", "code": code, "reason": exc.error.message[:120]})
            return
        response = error_response(exc.error)
        for k, v in exc.headers.items():
            response.headers[k] = v
        await response(scope, receive, send)


class Denied(Exception):
    def __init__(self, error: GatewayError, headers: dict[str, str] | None = None) -> None:
        super().__init__(error.message)
        self.error = error
        self.headers = headers or {}


class Limited(Denied):
    def __init__(self, message: str, type_: str, retry_after_s: int) -> None:
        super().__init__(GatewayError(message, status=429, type=type_), {"Retry-After": str(max(1, retry_after_s))})


def _is_ip(host: str) -> bool:
    import ipaddress

    try:
        ipaddress.ip_address(host.strip("[]"))
        return True
    except ValueError:
        return False


def _replay_one(message: Message) -> Receive:
    async def receive() -> Message:
        return message

    return receive


def _method_allowed(scope: Scope) -> None:
    """405 listing every documented method of the path in `Allow` (the router lists one route's only)."""
    app = scope.get("app")
    table = getattr(app, "_storymotion_methods", None) if app is not None else None
    if table is None and app is not None and hasattr(app, "openapi"):
        table = []
        for path, ops in app.openapi().get("paths", {}).items():
            regex = re.compile("^" + re.sub(r"\\{[^/}]+\\}", "[^/]+", re.escape(path)) + "$")
            table.append((regex, {m.upper() for m in ops if m in ("get", "post", "put", "delete", "patch")}))
        app._storymotion_methods = table  # a cache on the app it describes
    method, path = scope.get("method", "GET"), scope.get("path", "")
    for regex, methods in table or ():
        if regex.match(path):
            if method in methods:
                return
            allow = ", ".join(sorted(methods))
            raise Denied(GatewayError(f"{method} is not allowed on {path}; use {allow}", status=405,
                                      type="method_not_allowed"), {"Allow": allow})
