"""The public API (FastAPI). Thin: routes live in gateway/routes/, the work in gateway/pipeline/.

`create_app(settings, stages=...)` is the factory the web player and the jobs
 extend with their own routers. Heavy things (database, models, HTTP clients) are
built once in the lifespan, the pipeline with the request limits of the security settings, or
handed in (tests pass `pipeline=` to share one across apps; it checks requests with the limits
it was built with).
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from starlette.concurrency import run_in_threadpool

from gateway.errors import ERROR_RESPONSES, install_error_handlers
from gateway.jobs.plugin import install_jobs
from gateway.openapi import add_raw_body_models
from gateway.pipeline.factory import build_pipeline
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.routes import contract, generate, health, meta, rigs, stream, web
from gateway.security.install import describe_security, install_security
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings
from gateway.settings import GatewaySettings

log = logging.getLogger("storymotion.gateway")


class GatewayApp(FastAPI):
    """The gateway's app. Its OpenAPI document adds what FastAPI does not collect: the raw-body
    models (gateway.openapi) and the security layer's scheme and answers (gateway.security)."""

    def openapi(self) -> dict[str, Any]:
        if self.openapi_schema:
            return self.openapi_schema
        schema = super().openapi()  # cached by FastAPI; completed in place
        add_raw_body_models(schema)
        describe_security(schema, self.state.keyring, self.state.limits)
        return schema


def create_app(
    settings: GatewaySettings | None = None,
    stages: Stages | None = None,
    *,
    db=None,  # noqa: ANN001 - motiondb.MotionDatabase; opened from settings.db_dir when None
    pipeline: Pipeline | None = None,
) -> FastAPI:
    settings = settings or GatewaySettings()
    security = SecuritySettings()
    limits = Limits.from_settings(security)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        owned = pipeline is None
        try:
            if owned:
                app.state.pipeline = await run_in_threadpool(build_pipeline, settings, stages, db, limits)
            log.info("gateway ready (%s mode)", settings.gateway_mode)
            try:
                yield
            finally:
                if owned:
                    app.state.pipeline.stages.close()
        finally:
            await app.state.redis.close()  # the jobs' Redis client, made on first use

    app = GatewayApp(
        title="StoryMotion gateway",
        version="1.0.0",
        description=(
            "Long written stories to long 3D character animation, streamed while it is made.\n\n"
            "`POST /v1/generate` streams in the requested `format`. **WebSocket `/v1/stream`** (not listed "
            "below, OpenAPI has no WebSockets): send one GenerateRequest JSON text message; the server sends "
            "the stream messages of proto/v1/gateway.py as text (PlanMessage, PickMessage and FramesMessage "
            "interleaved, DoneMessage; or one ErrorMessage) and closes. Closing the socket stops the "
            "generation. Its machine-readable contract: the AsyncAPI document at `GET /asyncapi.json`. "
            "Every error is `{\"error\": {\"type\", \"message\", \"field\"}}`; a stage that "
            "is down is a 503 with Retry-After naming it."
        ),
        lifespan=lifespan,
        responses={k: v for k, v in ERROR_RESPONSES.items() if k in (422, 503)},
    )
    app.state.settings = settings
    app.state.pipeline = pipeline
    if pipeline is not None and pipeline.limits is None:
        log.warning("the pipeline handed in has no request limits: scene size and motion length are not checked")
    install_error_handlers(app)
    routers = (health.router, meta.router, rigs.router, generate.router, stream.router, contract.router)
    for router in routers:
        app.include_router(router)
    # Jobs: /v1/jobs on Redis; then API keys, rate limits and CORS in front of /v1.
    install_security(app, settings, install_jobs(app, security_settings=security), security, limits)
    # The web player: /, /static/*, /vendor/three/* (npm), /examples/stories*.
    app.include_router(web.web_router(settings.web_dir))
    return app
