"""The OpenAPI document as client generators read it: the models that no route returns as JSON.

The stream messages (NDJSON lines, SSE `data`, WebSocket texts) and the job events travel
inside raw bodies, so FastAPI, which collects the models of JSON bodies only, would leave them
out; `add_raw_body_models(schema)` (called by gateway.app.GatewayApp.openapi) adds them as
named component schemas (the `StreamMessage` union included) that the media types'
`itemSchema` / `contentSchema` refer to. A generated client then has PlanMessage,
FramesMessage, ... to parse a streamed line with. Names that FastAPI already made are kept as
they are.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, TypeAdapter

from proto.v1.gateway import (
    CastMessage,
    CastResult,
    DoneMessage,
    ErrorMessage,
    FramesMessage,
    PickMessage,
    PlanMessage,
    StreamMessage,
)
from proto.v1.jobs import JobEvent

REF_TEMPLATE = "#/components/schemas/{model}"
# CastResult: the JSON result of a story with several characters (a GenerateResult for one)
RAW_BODY_MODELS: tuple[type[BaseModel], ...] = (PlanMessage, PickMessage, FramesMessage, DoneMessage, ErrorMessage,
                                                CastMessage, JobEvent, CastResult)


def component_schemas() -> dict[str, dict[str, Any]]:
    """Named JSON Schemas (as the server writes them) of the raw-body models and their parts."""
    out: dict[str, dict[str, Any]] = {}
    adapters: list[tuple[str, TypeAdapter[Any]]] = [("StreamMessage", TypeAdapter(StreamMessage))]
    adapters += [(m.__name__, TypeAdapter(m)) for m in RAW_BODY_MODELS]
    for name, adapter in adapters:
        schema = adapter.json_schema(ref_template=REF_TEMPLATE, mode="serialization")
        out.update(schema.pop("$defs", {}))
        out[name] = schema
    # A message's `type` has a default in proto (code builds one without it) but is always on
    # the wire: required here, so typed clients narrow a StreamMessage on it.
    union = out["StreamMessage"]
    key = union["discriminator"]["propertyName"]
    for ref in union["oneOf"]:
        member = out[ref["$ref"].rsplit("/", 1)[1]]
        member["required"] = [key, *(r for r in member.get("required", []) if r != key)]
    return out


def add_raw_body_models(schema: dict[str, Any]) -> None:
    """Add the raw-body models to the OpenAPI document `schema`'s components (gateway.app.GatewayApp.openapi)."""
    comps = schema.setdefault("components", {}).setdefault("schemas", {})
    for name, body in component_schemas().items():
        comps.setdefault(name, body)
