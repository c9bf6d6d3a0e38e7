"""Installing the security layer on the gateway app (imported through gateway.security).

`install_security(app, gateway_settings, redis, settings, limits)` (called by
gateway.app.create_app, which builds the pipeline with the same limits): checks the bind
address (no keys -> loopback only, else refuse to start), adds the security middleware and
CORS for the configured origins. `describe_security(schema, keyring, limits)` declares the API
key and the 401/413/429 answers in the app's OpenAPI document (gateway.app.GatewayApp.openapi).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from fastapi import FastAPI
from starlette.middleware.cors import CORSMiddleware

from gateway.jobs.connection import RedisProvider
from gateway.security.budget import OutputBudget
from gateway.security.keys import KeyRing, check_bind
from gateway.security.limits import Limits
from gateway.security.logscrub import install_log_redaction
from gateway.security.middleware import SecurityMiddleware, protected
from gateway.security.settings import SecuritySettings
from gateway.security.streamrate import StreamRate

if TYPE_CHECKING:
    from gateway.settings import GatewaySettings

_ENVELOPE = {"$ref": "#/components/schemas/ErrorEnvelope"}
_ADDED = {
    "401": "No API key, or an unknown one",
    "413": "Request body, scene or batch too large",
    "429": "Rate or concurrency limit of this API key reached; see Retry-After",
    "503": "A stage or Redis is unavailable; see Retry-After",
}


def install_security(app: FastAPI, gateway_settings: GatewaySettings, redis: RedisProvider,
                     settings: SecuritySettings, limits: Limits, host: str | None = None) -> KeyRing:
    """The security layer in front of /v1; `limits` (Limits.from_settings(settings)) are the ones
    the app's pipeline checks requests with, kept on app.state for the jobs and the WebSocket."""
    keyring = KeyRing.from_settings(settings.api_keys, settings.api_keys_file)
    check_bind(host or gateway_settings.gateway_host, keyring)
    install_log_redaction()  # ?api_key= (the web player's WebSocket) never reaches a log
    app.state.keyring = keyring
    app.state.limits = limits
    app.state.output_budget = OutputBudget(gateway_settings.max_output_joint_frames_per_key)
    app.state.stream_rate = StreamRate(getattr(gateway_settings, "stream_frames_per_s_per_key", 6000.0))

    app.add_middleware(SecurityMiddleware, keyring=keyring, settings=settings, redis=redis,
                       retry_after_s=getattr(gateway_settings, "retry_after_s", 5))
    if settings.cors_origins:  # outermost, so that 401/429 answers carry CORS headers too
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_credentials=False,
                           allow_methods=["GET", "POST", "DELETE", "OPTIONS"],
                           allow_headers=["Authorization", "X-API-Key", "Content-Type"],
                           expose_headers=["Retry-After", "X-StoryMotion-Frames", "X-StoryMotion-Fps"])

    return keyring


def describe_security(schema: dict[str, Any], keyring: KeyRing, limits: Limits) -> None:
    """The API key scheme, the security layer's answers on the protected operations, the job
    links and the configured batch limit, added to the app's OpenAPI document `schema`."""
    comps = schema.setdefault("components", {})
    comps.setdefault("securitySchemes", {})["ApiKey"] = {
        "type": "http", "scheme": "bearer",
        "description": "An API key: `Authorization: Bearer <key>` (or the header `X-API-Key: <key>`).",
    }
    for path, ops in schema.get("paths", {}).items():
        if not protected(path):
            continue
        for method, op in ops.items():
            if not isinstance(op, dict) or method not in ("get", "post", "put", "delete", "patch"):
                continue
            if not keyring.empty:
                op.setdefault("security", [{"ApiKey": []}])
            responses = op.setdefault("responses", {})
            if "requestBody" in op:
                responses.setdefault("400", {"description": "Malformed request body (not JSON)",
                                             "content": {"application/json": {"schema": _ENVELOPE}}})
            for code, desc in _ADDED.items():
                if code == "401" and keyring.empty:
                    continue
                responses.setdefault(code, {"description": desc,
                                            "content": {"application/json": {"schema": _ENVELOPE}}})
    _job_links(schema)
    batch = comps.get("schemas", {}).get("JobCreateBatch", {}).get("properties", {}).get("batch")
    if batch is not None:  # the configured limit, not the schema's hard cap
        batch["maxItems"] = min(batch.get("maxItems", limits.max_batch_jobs), limits.max_batch_jobs)


def _job_links(schema: dict) -> None:
    """OpenAPI links from POST /v1/jobs to the job's other operations (clients and fuzzers follow them)."""
    post = schema.get("paths", {}).get("/v1/jobs", {}).get("post")
    if not post or "202" not in post.get("responses", {}):
        return
    job_id = {"job_id": "$response.body#/jobs/0/id"}
    post["responses"]["202"]["links"] = {
        name: {"operationId": op, "parameters": job_id}
        for name, op in (("GetJob", "get_job"), ("GetJobResult", "get_job_result"),
                         ("GetJobEvents", "get_job_events"), ("DeleteJob", "delete_job"))
    }
