"""ASGI app factories for gateways the tests run as real servers (`uvicorn --factory`)."""

from __future__ import annotations


def fake_app():  # FastAPI
    """The real gateway app (routes, security, jobs) on the fake stages of tests/gateway/fakes.py."""
    from gateway.app import create_app
    from tests.jobs.factories import slow_fake_pipeline

    return create_app(pipeline=slow_fake_pipeline())
