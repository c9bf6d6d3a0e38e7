"""GET /asyncapi.json: the WebSocket stream's machine-readable contract (gateway/asyncapi.py)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from gateway.asyncapi import asyncapi_document

router = APIRouter(tags=["meta"])


@router.get("/asyncapi.json", operation_id="get_asyncapi", response_model=dict[str, Any],
            summary="The AsyncAPI 3.0 document of WS /v1/stream")
async def asyncapi(request: Request) -> dict[str, Any]:
    """What OpenAPI cannot describe: the WebSocket stream's messages, as AsyncAPI 3.0 (JSON Schemas
    generated from the same proto models as this document's)."""
    doc = getattr(request.app.state, "asyncapi", None)
    if doc is None:  # built once per app
        doc = request.app.state.asyncapi = asyncapi_document(request.app.title, request.app.version)
    return doc
