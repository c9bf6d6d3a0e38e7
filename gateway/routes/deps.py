"""Dependencies shared by the routes (Annotated aliases)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request, WebSocket

from gateway.errors import StageUnavailable
from gateway.pipeline.orchestrator import Pipeline


def _pipeline(app) -> Pipeline:  # noqa: ANN001
    pipeline = getattr(app.state, "pipeline", None)
    if pipeline is None:
        raise StageUnavailable("gateway", "still loading", app.state.settings.retry_after_s)
    return pipeline


def get_pipeline(request: Request) -> Pipeline:
    return _pipeline(request.app)


def get_ws_pipeline(websocket: WebSocket) -> Pipeline:
    return _pipeline(websocket.app)


PipelineDep = Annotated[Pipeline, Depends(get_pipeline)]
WsPipelineDep = Annotated[Pipeline, Depends(get_ws_pipeline)]
