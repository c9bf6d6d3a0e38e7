"""schemathesis against the running gateway's OpenAPI (`--checks all`, a request timeout).

A real server (uvicorn) on loopback with API keys, Redis and one worker, on the fake stages;
at least 1,000 generated requests (30 in the quick mode that make test runs); no 5xx, no
undocumented status, content type, header or body. Failures of the two data-acceptance checks
(ST201/ST202) are reported, not fatal: they come from cross-field rules (`scene` xor
`scene_name`, a scene's bounds) that JSON Schema does not state; everything else fails the test,
and so does a phase that ends on an error (tests/jobs/schemathesis_hooks.py fixes the one
schemathesis 4.32.5 meets in its negative generation here).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from gateway.security.keys import hash_key
from tests.jobs.conftest import ROOT, free_port

KEY = "storymotion_schemathesis_key_0123456789"
TOLERATED = {"ST201", "ST202"}  # negative_data_rejection / positive_data_acceptance, see above


# full: every phase, 50 examples an operation (>= 1,000 requests; ~30 s alone, ~90 s on a busy
# 2-core machine: beyond the default suite's budget, make test-all); quick: the examples and
# fuzzing phases, 3 an operation (make test), so the run itself cannot rot unnoticed
SIZES = {"quick": (3, 30, ["--phases", "examples,fuzzing"]), "full": (50, 1000, [])}  # [] = every phase


@pytest.mark.parametrize("size", [pytest.param("quick"), pytest.param("full", marks=pytest.mark.slow)])
def test_schemathesis_all_checks(size: str, redis_server, workers, tmp_path: Path) -> None:
    examples, fewest, phases = SIZES[size]
    workers.start(1, STORYMOTION_TEST_PICK_DELAY_S="0")
    port = free_port(8790)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "STORYMOTION_REDIS_URL": redis_server.url,
           "STORYMOTION_API_KEYS": f"tester=sha256:{hash_key(KEY)}", "STORYMOTION_RATE_PER_S": "1000",
           "STORYMOTION_RATE_BURST": "2000", "STORYMOTION_MAX_STREAMS_PER_KEY": "64",
           "STORYMOTION_TEST_PICK_DELAY_S": "0"}
    log = open(tmp_path / "gateway.log", "wb")  # noqa: SIM115
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "tests.jobs.apps:fake_app",
                               "--host", "127.0.0.1", "--port", str(port)], cwd=ROOT, env=env,
                              stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        st = Path(sys.executable).with_name("schemathesis")
        run = subprocess.run(
            [str(st), "run", f"http://127.0.0.1:{port}/openapi.json", "--checks", "all", "--request-timeout", "10",
             "--max-examples", str(examples), *phases, "--workers", "1", "--seed", "7",
             "-H", f"Authorization: Bearer {KEY}", "--output-truncate", "true"],
            cwd=tmp_path, capture_output=True, text=True, timeout=300 if size == "quick" else 900,
            # the fix to schemathesis's negative generation of arrays of unions (see the module)
            env={**os.environ, "PYTHONPATH": str(ROOT), "SCHEMATHESIS_HOOKS": "tests.jobs.schemathesis_hooks"},
        )
        out = run.stdout + run.stderr
        print(out[-6000:])
        generated = re.search(r"(\d+) generated", out)
        assert generated is not None, out[-3000:]
        assert int(generated.group(1)) >= fewest
        codes = set(re.findall(r"❌ (ST\d+) ", out))
        assert "Server error" not in out and "ST100" not in codes
        # no phase ended on an error of its own (a generator's Schema Error ended the stateful
        # phase early: 912 requests of the 1,000)
        assert "Schema Error" not in out and "🚫" not in out, out[-3000:]
        assert codes <= TOLERATED, f"schemathesis failures beyond {TOLERATED}: {codes - TOLERATED}"
        # The exit code agrees with the findings read above: 0 when there are none, 1 only when
        # every one is a listed, known finding. Any other code (2: a usage or schema error, an
        # interrupted run) or a 1 without a finding we could read is a failure, not a pass.
        if codes:
            assert run.returncode == 1, (run.returncode, codes, out[-3000:])
        else:
            assert run.returncode == 0, (run.returncode, out[-3000:])
    finally:
        server.terminate()
        try:
            server.wait(10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait(5)
        log.close()
