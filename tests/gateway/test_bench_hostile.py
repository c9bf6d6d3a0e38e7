"""`storymotion bench hostile --quick`: a real gateway process under a few hostile
requests of every kind still serves another key, answers each with a clear refusal, and goes
back to idle within the request deadline."""

from __future__ import annotations

import math
import shutil

import pytest

from bench.bench_hostile import DEADLINE_S, KINDS, run_bench

# What a refusal looks like per kind: HTTP 4xx with the envelope's type, an in-band WebSocket
# error type, or a close code (1009: the message is over the size limit)
REFUSALS = {
    "ws_oversize_message": {"close 1009", "request_too_large request_too_large"},
    "ws_binary_frame": {"bad_request bad_request", "too_many_streams too_many_streams"},
    "ws_never_speaks": {"request_timeout request_timeout", "too_many_streams too_many_streams"},
}


@pytest.mark.skipif(shutil.which("redis-server") is None,
                    reason="redis-server is not installed (scripts/setup-system.sh installs it)")
def test_quick_hostile_bench() -> None:
    result = run_bench(quick=True)
    assert set(result["kinds"]) == set(KINDS)
    for kind, seen in result["kinds"].items():
        answers = seen["answers"]
        assert sum(answers.values()) == result["per_kind"], (kind, answers)
        assert seen["slowest_s"] < DEADLINE_S, (kind, seen)
        for answer in answers:
            if kind in REFUSALS:
                assert answer in REFUSALS[kind], (kind, answers)
            elif kind == "batch_of_100_stories":  # one batch may go (the key is then in debt), the rest wait
                assert answer.startswith(("202", "429 rate_limited")), (kind, answers)
            elif kind == "job_events_flood":  # within the key's stream slots a stream is served
                assert answer.startswith(("200", "429 too_many_streams")), (kind, answers)
            else:
                code = int(answer.split()[0])
                assert 400 <= code < 500 and len(answer.split()) == 2, (kind, answers)
    assert result["still_serves"]
    assert result["cpu_idle_after_s"] <= DEADLINE_S
    assert math.isfinite(result["ratio"]) and result["ratio"] > 0
