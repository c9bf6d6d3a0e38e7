"""The WebSocket stream's machine-readable contract: GET /asyncapi.json is a valid
AsyncAPI 3.0 document (checked against the AsyncAPI specification's own JSON Schema, npm
@asyncapi/specs), and what a real gateway (uvicorn, the real pipeline) sends on WS /v1/stream
validates against it, message by message."""

from __future__ import annotations

import json

import httpx
import jsonschema
import pytest
from referencing import Registry, Resource
from referencing.jsonschema import DRAFT7, DRAFT202012
from websockets.exceptions import ConnectionClosedOK
from websockets.sync.client import connect

from tests.clients.conftest import NPM

STORY = "He walks to the fountain. He waves his right hand. Then he runs to the bench."
DOC_URI = "urn:storymotion:asyncapi"


def spec_validator() -> jsonschema.Draft7Validator:
    """The AsyncAPI 3.0.0 specification's JSON Schema (draft-07, its definitions keyed by $id)."""
    spec = json.loads((NPM / "@asyncapi" / "specs" / "schemas" / "3.0.0.json").read_text())
    registry: Registry = Resource.from_contents(spec, default_specification=DRAFT7) @ Registry()
    return jsonschema.Draft7Validator(spec, registry=registry)


def payload_validator(doc: dict, message: str) -> jsonschema.Draft202012Validator:
    """A validator of one message of the document, by the payload it declares."""
    payload = doc["components"]["messages"][message]["payload"]
    assert payload["schemaFormat"] == "application/schema+json;version=draft-2020-12"
    registry: Registry = Registry().with_resource(DOC_URI, Resource.from_contents(
        doc, default_specification=DRAFT202012))
    return jsonschema.Draft202012Validator({"$ref": DOC_URI + payload["schema"]["$ref"]}, registry=registry)


def stream(url: str, request: dict) -> list[dict]:
    with connect(url.replace("http://", "ws://") + "/v1/stream", open_timeout=30, max_size=None) as ws:
        ws.send(json.dumps(request))
        out = []
        try:
            while True:
                out.append(json.loads(ws.recv(timeout=120)))
        except ConnectionClosedOK:  # the server closes (1000) after the last message
            return out


@pytest.fixture
def asyncapi(client_generators, served) -> dict:
    r = httpx.get(served + "/asyncapi.json", timeout=30)
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/json")
    return r.json()


def test_asyncapi_document_is_valid_and_names_every_stream_message(asyncapi) -> None:
    errors = [f"{list(e.absolute_path)}: {e.message}" for e in spec_validator().iter_errors(asyncapi)]
    assert errors == []
    assert asyncapi["asyncapi"] == "3.0.0" and asyncapi["channels"]["stream"]["address"] == "/v1/stream"
    ops = asyncapi["operations"]
    assert ops["receiveGenerateRequest"]["action"] == "receive" and ops["sendStream"]["action"] == "send"
    sent = [m["$ref"].rsplit("/", 1)[1] for m in ops["sendStream"]["messages"]]
    assert sent == ["PlanMessage", "PickMessage", "FramesMessage", "DoneMessage", "ErrorMessage", "CastMessage"]
    # and the spec's schema catches a broken document (an operation without its channel)
    broken = {**asyncapi, "operations": {"x": {"action": "send"}}}
    assert list(spec_validator().iter_errors(broken))


def test_real_stream_messages_validate_against_the_asyncapi(asyncapi, served) -> None:
    request = {"story": STORY, "scene_name": "park", "blend_method": "inertialization"}
    payload_validator(asyncapi, "GenerateRequest").validate(request)
    messages = stream(served, request)
    kinds = [m["type"] for m in messages]
    assert kinds[0] == "plan" and kinds[-1] == "done" and {"pick", "frames"} <= set(kinds), kinds
    by_kind = {
        "plan": "PlanMessage", "pick": "PickMessage", "frames": "FramesMessage", "done": "DoneMessage",
        "error": "ErrorMessage"}
    validators = {k: payload_validator(asyncapi, name) for k, name in by_kind.items()}
    for i, m in enumerate(messages):
        errors = [e.message for e in validators[m["type"]].iter_errors(m)]
        assert errors == [], (i, m["type"], errors[:3])
        # a message of one kind is no other kind's (the `type` discriminates)
        assert [k for k, v in validators.items() if v.is_valid(m)] == [m["type"]]
    frames = next(m for m in messages if m["type"] == "frames")
    broken = {**frames, "frames": [{k: v for k, v in frames["frames"][0].items() if k != "root"}]}
    assert not validators["frames"].is_valid(broken)  # the schema does check the frames

    bad = {"story": STORY, "scene_name": "park", "seed": "7"}
    assert not payload_validator(asyncapi, "GenerateRequest").is_valid(bad)
    [error] = stream(served, bad)
    validators["error"].validate(error)
    assert error["error"]["field"] == "seed" and error["error"]["type"] == "validation_error"
