"""Fixtures of the gateway tests: the real pipeline, loaded once per session."""

from __future__ import annotations

import pytest

from gateway.settings import GatewaySettings


@pytest.fixture(scope="session")
def real_stages(motion_db):  # tests/conftest.py opens the database
    """The three real stages in process (scheduler, retrieval matcher, blender), loaded once."""
    from gateway.pipeline.factory import embedded_stages

    return embedded_stages(motion_db, GatewaySettings())


@pytest.fixture(scope="session")
def real_pipeline(motion_db, real_stages):
    from gateway.pipeline.factory import build_pipeline

    return build_pipeline(GatewaySettings(gateway_mode="embedded"), real_stages, motion_db)
