"""The OpenAPI document as client generators read it; tests/clients/test_openapi_clients.py
generates real clients from it."""

from __future__ import annotations

import json
import re

from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.settings import GatewaySettings
from tests.gateway.fakes import fake_pipeline


def spec() -> dict:
    with TestClient(create_app(GatewaySettings(), pipeline=fake_pipeline())) as client:
        return client.get("/openapi.json").json()


def test_every_operation_has_a_short_explicit_id() -> None:
    ids = [op["operationId"] for ops in spec()["paths"].values() for op in ops.values()]
    assert len(ids) == len(set(ids))
    # FastAPI's default ids end in the path and method (generate_v1_generate_post)
    assert all(re.fullmatch(r"[a-z]+(_[a-z]+)*", i) and not re.search(r"_(get|post|delete)$", i) for i in ids), ids
    assert {"generate", "create_jobs", "get_job", "get_job_result", "get_job_events", "list_scenes"} <= set(ids)


def test_json_results_come_first_and_streams_are_raw_bodies() -> None:
    s = spec()
    for path, method in (("/v1/generate", "post"), ("/v1/jobs/{job_id}/result", "get")):
        content = s["paths"][path][method]["responses"]["200"]["content"]
        assert next(iter(content)) == "application/json"
        assert content["application/json"]["schema"] == {"$ref": "#/components/schemas/GenerateResult"}
        for media, body in content.items():
            if media != "application/json" and "schema" in body:
                assert body["schema"]["type"] == "string", media  # text or binary, never a JSON object
    gen = s["paths"]["/v1/generate"]["post"]["responses"]["200"]["content"]
    assert gen["application/x-ndjson"]["itemSchema"] == {"$ref": "#/components/schemas/StreamMessage"}
    assert "schema" not in gen["text/event-stream"] and "itemSchema" in gen["text/event-stream"]
    events = s["paths"]["/v1/jobs/{job_id}/events"]["get"]["responses"]["200"]["content"]
    assert list(events) == ["text/event-stream"]  # never JSON


def test_stream_messages_are_named_components_and_jobspec_has_no_inline_variants() -> None:
    doc = spec()
    comps = doc["components"]["schemas"]
    for name in ("PlanMessage", "PickMessage", "FramesMessage", "DoneMessage", "ErrorMessage", "CastMessage",
                 "JobEvent", "CastResult"):
        assert comps[name]["type"] == "object", name
    union = comps["StreamMessage"]
    assert union["discriminator"]["propertyName"] == "type"
    assert {r["$ref"].rsplit("/", 1)[1] for r in union["oneOf"]} == {
        "PlanMessage", "PickMessage", "FramesMessage", "DoneMessage", "ErrorMessage", "CastMessage"}
    assert "oneOf" not in comps["JobSpec"] and "anyOf" not in comps["JobSpec"]
    refs = re.findall(r'"\$ref": "#/components/schemas/([^"]+)"', json.dumps(doc))
    assert set(refs) <= set(comps)


def test_job_routes_document_the_404_they_give_another_key_and_no_403() -> None:
    """Another key's job is a 404 (tests/jobs/test_api.py): a documented 403 would be a lie to
    client generators."""
    paths = spec()["paths"]
    jobs = {p: ops for p, ops in paths.items() if p.startswith("/v1/jobs/{job_id}")}
    assert len(jobs) == 3  # the job, its result, its events
    for path, ops in jobs.items():
        for method, op in ops.items():
            assert "403" not in op["responses"], (path, method)
            assert "another key" in op["responses"]["404"]["description"], (path, method)
