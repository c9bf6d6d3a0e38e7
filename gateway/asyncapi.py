"""The AsyncAPI 3.0 document of WS /v1/stream, which OpenAPI cannot describe (served at GET
/asyncapi.json beside /openapi.json; gateway/routes/contract.py).

Built from proto.v1.gateway's models, as the OpenAPI's component schemas are
(gateway.openapi.component_schemas): the client sends one GenerateRequest text message; the
server sends PlanMessage, then PickMessage and FramesMessage interleaved, then DoneMessage (or one
ErrorMessage), and closes; for a story with several characters a CastMessage first, and every
other message names its `character`. Operations are the gateway's view (AsyncAPI 3): it `receive`s the
request and `send`s the stream. The payloads are pydantic's JSON Schemas (draft 2020-12), which
each message's `schemaFormat` says.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, TypeAdapter

from gateway.openapi import REF_TEMPLATE, component_schemas
from proto.v1.gateway import (
    CastMessage,
    DoneMessage,
    ErrorMessage,
    FramesMessage,
    GenerateRequest,
    PickMessage,
    PlanMessage,
)

ASYNCAPI_VERSION = "3.0.0"
SCHEMA_FORMAT = "application/schema+json;version=draft-2020-12"
SERVER_MESSAGES: tuple[type[BaseModel], ...] = (PlanMessage, PickMessage, FramesMessage, DoneMessage, ErrorMessage,
                                                CastMessage)

_SUMMARIES = {
    "GenerateRequest": "The one message the client sends: the story, the scene and the options "
                       "(`format` is ignored: the stream is these JSON messages).",
    "PlanMessage": "First: the schedule, the skeleton and the frame count.",
    "PickMessage": "Retrieval's report for one segment, before that segment's first frames.",
    "FramesMessage": "Consecutive frames, in order.",
    "DoneMessage": "Last: metrics, sources, attribution and the timeline as generated; the server then closes (1000).",
    "ErrorMessage": "Instead of anything more: the error envelope's body; the server then closes (1000).",
    "CastMessage": "A story with several characters: first, the cast (with `final` false while the frames go "
                   "out as they are final: then a final one, with how the cast was kept apart, comes before the "
                   "done messages); every other message carries `character` (each character's plan, picks, "
                   "frames and done).",
}


def _message(name: str) -> dict[str, Any]:
    return {"name": name, "title": name, "summary": _SUMMARIES[name], "contentType": "application/json",
            "payload": {"schemaFormat": SCHEMA_FORMAT, "schema": {"$ref": REF_TEMPLATE.format(model=name)}}}


def asyncapi_discriminators(node: object) -> object:
    """`discriminator: {propertyName, mapping}` (OpenAPI's, as pydantic writes it) -> the property
    name alone, AsyncAPI Schema's form; everything else as it is (a new object, nested ones too)."""
    if isinstance(node, list):
        return [asyncapi_discriminators(n) for n in node]
    if not isinstance(node, dict):
        return node
    out = {k: asyncapi_discriminators(v) for k, v in node.items()}
    disc = out.get("discriminator")
    if isinstance(disc, dict):
        out["discriminator"] = disc["propertyName"]
    return out


def asyncapi_document(title: str, version: str) -> dict[str, Any]:
    """The AsyncAPI document of the stream (a plain dict, JSON-ready)."""
    schemas = component_schemas()
    request = TypeAdapter(GenerateRequest).json_schema(ref_template=REF_TEMPLATE, mode="validation")
    schemas.update(request.pop("$defs", {}))
    schemas["GenerateRequest"] = request
    names = ["GenerateRequest", *(m.__name__ for m in SERVER_MESSAGES)]
    ref = "#/channels/stream/messages/{}".format
    return {
        "asyncapi": ASYNCAPI_VERSION,
        "info": {
            "title": f"{title}: the WebSocket stream",
            "version": version,
            "description": "WS /v1/stream: send one GenerateRequest as a text message; the server answers with "
                           "the stream's messages as text (the same JSON as POST /v1/generate's NDJSON lines) "
                           "and closes. Closing the socket stops the generation. The HTTP API: /openapi.json.",
        },
        "defaultContentType": "application/json",
        "channels": {"stream": {
            "address": "/v1/stream",
            "title": "Generation stream",
            "description": "One generation per connection. With API keys on, the key goes in the "
                           "`Authorization: Bearer` (or `X-API-Key`) header of the upgrade request.",
            "messages": {n: {"$ref": f"#/components/messages/{n}"} for n in names},
        }},
        "operations": {
            "receiveGenerateRequest": {
                "action": "receive", "channel": {"$ref": "#/channels/stream"},
                "summary": "The client's one request (the first text message).",
                "messages": [{"$ref": ref("GenerateRequest")}],
            },
            "sendStream": {
                "action": "send", "channel": {"$ref": "#/channels/stream"},
                "summary": "PlanMessage, then PickMessage and FramesMessage interleaved, then DoneMessage; "
                           "or one ErrorMessage. Each has its kind in `type`. A story with several characters: "
                           "a CastMessage first, then every character's messages, each with its `character` "
                           "(and a final CastMessage before the done messages when the first was not final).",
                "messages": [{"$ref": ref(m.__name__)} for m in SERVER_MESSAGES],
            },
        },
        "components": {"messages": {n: _message(n) for n in names}, "schemas": asyncapi_discriminators(schemas)},
    }
