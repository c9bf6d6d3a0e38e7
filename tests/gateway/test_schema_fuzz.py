"""Property-based fuzzing of the public API from its own OpenAPI (schemathesis): no input gives a
500, every response matches its declared status codes, media types and schemas. (The
schemathesis CLI with its coverage phase also checks the SSE events; see gateway/README.md.)"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings

from gateway.app import create_app
from gateway.settings import GatewaySettings
from tests.gateway.fakes import fake_pipeline

APP = create_app(GatewaySettings(), pipeline=fake_pipeline())
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)

CHECKS = [
    schemathesis.checks.not_a_server_error,
    schemathesis.checks.status_code_conformance,
    schemathesis.checks.content_type_conformance,
    schemathesis.checks.response_schema_conformance,
]


@schema.include(path_regex=r"^/(v1/(generate|skeleton|scenes)|healthz|readyz)").parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_public_api_conforms_to_its_openapi(case) -> None:
    case.call_and_validate(checks=CHECKS)
