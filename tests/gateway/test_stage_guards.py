"""The stages' own guards: a stage serving open on loopback answers loopback Host names
only (DNS rebinding), every stage holds request bodies to a byte limit (413, the envelope), and
the gateway's output lease counts the joints of the rig the frames leave on."""

from __future__ import annotations

import httpx
import pytest
from fastapi import FastAPI, Request

from runtime.httpserver import BodyLimit
from runtime.service_auth import LoopbackHostMiddleware


def _echo_app() -> FastAPI:
    app = FastAPI()

    @app.post("/v1/echo")
    async def echo(request: Request) -> dict:
        return {"bytes": len(await request.body())}

    @app.get("/healthz")
    async def health() -> dict:
        return {"ok": True}

    return app


async def test_an_open_stage_answers_loopback_host_names_only() -> None:
    app = LoopbackHostMiddleware(_echo_app())
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1:8001") as c:
        assert (await c.get("/healthz")).status_code == 200
        assert (await c.get("/healthz", headers={"Host": "localhost:8001"})).status_code == 200
        r = await c.post("/v1/echo", content=b"{}", headers={"Host": "rebound.attacker.example:8001"})
        assert r.status_code == 403 and r.json()["error"]["field"] == "Host"


async def test_a_stage_body_over_its_limit_is_a_413() -> None:
    app = BodyLimit(_echo_app(), 1024)
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1") as c:
        assert (await c.post("/v1/echo", content=b"x" * 1000)).json() == {"bytes": 1000}
        r = await c.post("/v1/echo", content=b"x" * 2000)  # by its Content-Length
        assert r.status_code == 413 and r.json()["error"]["type"] == "request_too_large"

        async def chunks():  # no Content-Length: counted as it arrives
            for _ in range(4):
                yield b"x" * 600

        r = await c.post("/v1/echo", content=chunks())
        assert r.status_code == 413 and r.json()["error"]["type"] == "request_too_large"


@pytest.mark.parametrize("rig", [None, "mannequin"])
def test_the_output_lease_counts_the_output_rigs_joints(real_pipeline, rig: str | None) -> None:
    from gateway.pipeline.framing import frame_count
    from gateway.security.budget import OutputBudget, start_within_budget
    from proto.v1.gateway import GenerateRequest
    from tests.golden import golden

    pipeline = real_pipeline
    request = GenerateRequest(**{**golden.REQUEST, "format": "json", **({"rig": {"name": rig}} if rig else {})})
    budget = OutputBudget(10**9)
    generation, lease = start_within_budget(pipeline, request, budget, "k")
    try:
        njoints = (generation.retargeter.target.skeleton.njoints if rig else real_pipeline.db.skeleton.njoints)
        assert lease is not None and lease.amount == frame_count(generation.planned.duration_s, 30.0) * njoints
        assert budget.used("k") == lease.amount
    finally:
        lease.release()
        generation.close()
    assert budget.used("k") == 0
