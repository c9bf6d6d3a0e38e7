"""Clients generated from the served OpenAPI work, as a game server would use them.

A real gateway (uvicorn on a free loopback port, the real pipeline, jobs on a real redis-server
with one real `storymotion worker`) serves /openapi.json; from it
- openapi-python-client (pinned, its own venv) generates a Python client, with no warning but
  the one for GET /v1/character.glb (model/gltf-binary, a media type it cannot type), and
  tests/clients/openapi_python_calls.py, run in the generator's venv, calls it: generate in JSON,
  a job (submit, poll, result), two errors parsed into ErrorEnvelope, the NDJSON stream's lines
  as the generated models; generated again with the README's content_type_overrides, no warning
  at all, and the character GLB comes back as bytes;
- openapi-typescript generates TypeScript types, and tsc type-checks a small client against
  them (and finds the mistakes of a wrong one).
Set-up: scripts/setup-openapi-clients.sh (run here; skips what is there).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from gateway.app import create_app
from gateway.settings import GatewaySettings
from tests.clients.conftest import GENERATOR
from tests.gateway.servers import serve
from tests.jobs.conftest import redis_server, workers  # noqa: F401 - fixtures

HERE = Path(__file__).resolve().parent
TS = HERE / "openapi"


@pytest.fixture
def gateway(real_pipeline, redis_server, workers, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:  # noqa: F811
    """A real gateway and a real worker (the real pipeline in both) on a fresh Redis: its URL."""
    monkeypatch.setenv("STORYMOTION_REDIS_URL", redis_server.url)
    workers.start(1, ready_timeout=180, STORYMOTION_WORKER_PIPELINE_FACTORY="", STORYMOTION_JOB_TIMEOUT_S="180")
    with serve(create_app(GatewaySettings(), pipeline=real_pipeline)) as url:
        yield url


def warnings_of(generator_output: str) -> list[str]:
    """The 'WARNING ...' headings openapi-python-client prints, one per problem it met."""
    return re.findall(r"^WARNING .*$", generator_output, flags=re.M)


def test_python_client_generated_from_the_served_openapi_works(client_generators, gateway, tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{GENERATOR.parent}{os.pathsep}{os.environ['PATH']}"}  # its ruff hooks
    gen = subprocess.run([str(GENERATOR), "generate", "--url", f"{gateway}/openapi.json", "--meta", "none",
                          "--output-path", str(tmp_path / "storymotion_client")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    out = gen.stdout + gen.stderr
    assert gen.returncode == 0, out
    assert warnings_of(out) == ["WARNING parsing GET /v1/character.glb within meta."], out
    assert "Unsupported content_type model/gltf-binary" in out and "duplicate" not in out, out
    assert "Skipping Integration" not in out, out  # the post hooks (ruff) ran
    # with the README's config (model/gltf-binary read as bytes): no warning at all
    (tmp_path / "glb.yaml").write_text("content_type_overrides:\n  model/gltf-binary: application/octet-stream\n")
    gen = subprocess.run([str(GENERATOR), "generate", "--url", f"{gateway}/openapi.json", "--meta", "none",
                          "--config", "glb.yaml", "--output-path", str(tmp_path / "storymotion_client_glb")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert gen.returncode == 0 and warnings_of(gen.stdout + gen.stderr) == [], gen.stdout + gen.stderr

    calls = subprocess.run([str(GENERATOR.parent / "python"), str(HERE / "openapi_python_calls.py"), str(tmp_path),
                            gateway], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert calls.returncode == 0, calls.stdout[-3000:] + calls.stderr[-5000:]
    seen = json.loads(calls.stdout)
    g = seen["generate"]
    assert g["nframes"] == g["frames"] > 30 and g["fps"] == 30 and g["segments"] >= 2 and g["picks"] >= 2
    assert g["joints"][0] == "Hips" and len(g["first_frame"]["rotations"]) == len(g["joints"])
    assert g["first_frame"]["frame"] == 0 and g["attribution"].strip()
    j = seen["job"]
    assert j["created"] == [True] and j["statuses"][-1] == "complete" and j["format"] == "json", j
    # the worker ran the same request on the same database: the same motion as the direct call
    assert j["nframes"] == j["frames"] == j["report_nframes"] == g["nframes"]
    assert j["first_frame"] == g["first_frame"]
    assert seen["errors"]["422"]["type"] == "validation_error" and seen["errors"]["422"]["field"] == "fps"
    assert seen["errors"]["404"] == {"type": "not_found", "field": "job_id",
                                     "message": seen["errors"]["404"]["message"]}
    s = seen["stream"]
    assert s["kinds"][0] == "plan" and s["kinds"][-1] == "frames" and s["joints"] == len(g["joints"])
    assert s["first_frame"] == g["first_frame"]
    assert seen["character_glb"]["magic"] == "glTF" and seen["character_glb"]["bytes"] > 1000


def test_typescript_client_type_checks_against_openapi_typescript(client_generators, served, tmp_path: Path) -> None:
    node = shutil.which("node")
    assert node is not None, "node missing (scripts/setup-system.sh installs nodejs)"
    types = tmp_path / "schema.d.ts"
    # --default-non-nullable false: a request field with a default (seed, fps, ...) stays optional
    gen = subprocess.run([str(TS / "node_modules" / ".bin" / "openapi-typescript"), f"{served}/openapi.json",
                          "-o", str(types), "--default-non-nullable", "false"],
                         capture_output=True, text=True, timeout=120)
    assert gen.returncode == 0 and types.is_file(), gen.stdout + gen.stderr
    assert "warn" not in (gen.stdout + gen.stderr).lower(), gen.stdout + gen.stderr
    for name in ("openapi_ts_client.ts", "openapi_ts_client_wrong.ts"):
        shutil.copy(HERE / name, tmp_path / name)
    tsc = subprocess.run([str(TS / "node_modules" / ".bin" / "tsc"), "--noEmit", "--strict", "--target", "es2022",
                          "--module", "esnext", "--moduleResolution", "bundler", "--lib", "es2022,dom",
                          "openapi_ts_client.ts", "openapi_ts_client_wrong.ts"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=180)
    errors = re.findall(r"^(openapi_ts_client\w*)\.ts\((\d+),\d+\): error (TS\d+)", tsc.stdout, flags=re.M)
    assert tsc.returncode != 0 and errors, tsc.stdout + tsc.stderr
    assert [e for e in errors if e[0] == "openapi_ts_client"] == [], tsc.stdout
    wrong = (HERE / "openapi_ts_client_wrong.ts").read_text().splitlines()
    marked = {str(i) for i, line in enumerate(wrong, 1) if re.match(r"\s*[^/\s].*// error:", line)}  # code, then mark
    assert {line for _, line, _ in errors} == marked, tsc.stdout  # every planted mistake, and only those
