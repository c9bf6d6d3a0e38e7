"""Fixtures of the client tests: the pinned generators (scripts/setup-openapi-clients.sh) and a
real gateway serving its documents."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from gateway.app import create_app
from gateway.settings import GatewaySettings
from tests.gateway.servers import serve

ROOT = Path(__file__).resolve().parents[2]
GENERATOR = ROOT / ".cache" / "openapi-client-venv" / "bin" / "openapi-python-client"
NPM = Path(__file__).resolve().parent / "openapi" / "node_modules"


@pytest.fixture(scope="session")
def client_generators() -> None:
    """openapi-python-client's venv and the npm tools, installed if missing (a failure is a failure)."""
    run = subprocess.run(["bash", str(ROOT / "scripts" / "setup-openapi-clients.sh")], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert GENERATOR.is_file() and (NPM / ".bin" / "tsc").is_file(), run.stderr


@pytest.fixture
def served(real_pipeline) -> Iterator[str]:
    """A real gateway (uvicorn, the real pipeline) without a job queue: its URL."""
    with serve(create_app(GatewaySettings(), pipeline=real_pipeline)) as url:
        yield url
