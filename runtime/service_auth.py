"""Who may call a stage service: loopback by default, a shared token otherwise.

The stages (scheduler, retrieval, blender) have no API keys of their own: they serve the
gateway and its workers. `storymotion service <stage>` binds 127.0.0.1 by default and refuses
another address unless STORYMOTION_SERVICE_TOKEN (or STORYMOTION_SERVICE_TOKEN_FILE) holds a
shared secret of at least 24 characters; with one, every route but the health probes needs
`Authorization: Bearer <token>` (401 otherwise, the one error envelope), the WebSocket too.
The gateway's stage clients (gateway.pipeline.http) send the same setting.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import json
import logging
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import SecretStr

from proto.v1.errors import error_envelope
from runtime.localnet import InsecureBind, check_bind, host_header_is_loopback
from runtime.server_limits import ServerLimits, StageServerSettings
from runtime.settings import StoryMotionSettings

if TYPE_CHECKING:
    from starlette.types import ASGIApp, Receive, Scope, Send

log = logging.getLogger("storymotion.services")

MIN_TOKEN_CHARS = 24
PUBLIC_PATHS = ("/healthz", "/readyz")


class ServiceAuthSettings(StoryMotionSettings):

    # Shared secret between the gateway (and workers) and the stage services; or a file holding it.
    service_token: SecretStr | None = None
    service_token_file: Path | None = None

    def token(self) -> str | None:
        return read_token(self.service_token, self.service_token_file)


def read_token(token: SecretStr | str | None, file: Path | None) -> str | None:
    """The token from its setting, else from its file; None when neither holds one."""
    value = token.get_secret_value() if isinstance(token, SecretStr) else token
    if value and value.strip():
        return value.strip()
    if file is not None:
        return Path(file).read_text(encoding="utf-8").strip() or None
    return None


def check_service_bind(name: str, host: str, token: str | None) -> None:
    if token is not None and len(token) < MIN_TOKEN_CHARS:
        raise InsecureBind(f"STORYMOTION_SERVICE_TOKEN must be at least {MIN_TOKEN_CHARS} characters")
    check_bind(host, credentials=token is not None, refusal=(
        f"refusing to serve the {name} service on {host} without a service token: set "
        "STORYMOTION_SERVICE_TOKEN (the same on the gateway and its workers), or bind to 127.0.0.1"))


def _digest(value: str) -> bytes:
    return hashlib.sha256(value.encode()).digest()


class ServiceTokenMiddleware:
    """Pure ASGI (streams untouched): `Authorization: Bearer <token>` on every non-probe route."""

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app = app
        self._digest = _digest(token)

    def _allowed(self, scope: Scope) -> bool:
        for name, value in scope.get("headers", ()):
            if name == b"authorization":
                raw = value.decode("latin-1")
                if raw[:7].lower() == "bearer ":
                    return hmac.compare_digest(_digest(raw[7:].strip()), self._digest)
        return False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or scope.get("path") in PUBLIC_PATHS or self._allowed(scope):
            await self.app(scope, receive, send)
            return
        error = error_envelope("unauthorized", "this stage needs the service token (Authorization: Bearer <token>)",
                               "Authorization")
        if scope["type"] == "websocket":
            message = await receive()
            if message.get("type") == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008, "reason": "service token required"})
            return
        body = json.dumps(error).encode()
        await send({"type": "http.response.start", "status": 401,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"www-authenticate", b'Bearer realm="storymotion-stage"')]})
        await send({"type": "http.response.body", "body": body})


class LoopbackHostMiddleware:
    """Pure ASGI, for a stage serving open on loopback (no token): a request whose Host header
    is not a loopback name is a 403 (a browser page under DNS rebinding sends its own name)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        host = next((v.decode("latin-1") for k, v in scope.get("headers", ()) if k == b"host"), None)
        if scope["type"] not in ("http", "websocket") or host_header_is_loopback(host):
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            message = await receive()
            if message.get("type") == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008, "reason": "loopback host names only"})
            return
        body = json.dumps(error_envelope("forbidden", "this stage serves open on loopback and answers requests for "
                                         "a loopback host name only", "Host")).encode()
        await send({"type": "http.response.start", "status": 403,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


def run_service(name: str, make_app: Callable[[], Any], host: str, port: int) -> None:
    """`storymotion service <name>`: check the bind, add the token check, serve (blocking) with
    deadlines on slow clients (runtime.httpserver, STORYMOTION_HEADER_TIMEOUT_S and the rest)."""
    from runtime import httpserver

    token = ServiceAuthSettings().token()
    try:
        check_service_bind(name, host, token)
    except InsecureBind as exc:
        raise SystemExit(f"error: {exc}") from None
    app = make_app()
    if token is not None:
        app = ServiceTokenMiddleware(app, token)
        log.info("%s: service token required on every route but %s", name, ", ".join(PUBLIC_PATHS))
    else:
        app = LoopbackHostMiddleware(app)
    server = StageServerSettings()
    limits = ServerLimits.from_settings(server)
    limits = dataclasses.replace(limits, max_request_bytes=server.stage_max_request_bytes)
    app = httpserver.BodyLimit(app, server.stage_max_request_bytes)
    httpserver.run(app, host, port, limits)
