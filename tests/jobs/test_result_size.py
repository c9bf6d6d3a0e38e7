"""The stored job result cap agrees with the body cap (gateway.jobs.result_size): by default it
follows STORYMOTION_MAX_MOTION_S, so a job the body cap lets through can be stored; a cap set
below that refuses a job with a 413 naming it once the job is planned, before anything is made;
and the bytes per joint-frame it counts on hold for real results in every stored format."""

from __future__ import annotations

import threading

import pytest

from gateway.encoders import ENCODERS
from gateway.errors import GatewayError
from gateway.jobs.result_size import (
    FLOOR_BYTES,
    STORED_BYTES_PER_JOINT_FRAME,
    expected_stored_bytes,
    result_cap,
)
from gateway.jobs.runner import Progress, generate_result, stored_result_cap
from gateway.jobs.settings import JobsSettings
from gateway.jobs.store import compress
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings
from gateway.validation import output_limit
from proto.v1.gateway import GenerateRequest
from proto.v1.jobs import JobSpec
from tests.gateway.fakes import fake_pipeline
from tests.jobs.conftest import story


def _limits(max_motion_s: float) -> Limits:
    return Limits.from_settings(SecuritySettings(max_motion_s=max_motion_s))


@pytest.mark.parametrize("max_motion_s", [60.0, 600.0, 3600.0, 7200.0])
def test_the_default_cap_holds_the_largest_body_the_motion_limit_allows(max_motion_s: float,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("STORYMOTION_MAX_RESULT_BYTES", raising=False)
    pipeline = fake_pipeline()
    cap = stored_result_cap(pipeline, _limits(max_motion_s), JobsSettings().max_result_bytes)
    largest = output_limit(pipeline, _limits(max_motion_s))  # joint-frames of the largest body
    assert cap >= expected_stored_bytes(largest) and cap >= FLOOR_BYTES
    # the Bandai skeleton (21 joints): 16 MiB up to 600 s, then growing with the limit
    bandai = result_cap(None, int(max_motion_s * 30) * 21)
    assert bandai == FLOOR_BYTES if max_motion_s <= 600 else bandai > FLOOR_BYTES


def test_an_explicit_cap_is_kept() -> None:
    assert result_cap(20_000, 10**9) == 20_000


def test_a_job_whose_result_cannot_be_stored_is_a_413_before_anything_is_generated() -> None:
    pipeline = fake_pipeline()
    started = []
    real_start = pipeline.start

    def start(*args, **kwargs):  # type: ignore[no-untyped-def]
        started.append(1)
        return real_start(*args, **kwargs)

    pipeline.start = start  # type: ignore[method-assign]
    limits = _limits(600.0)
    spec = JobSpec(story=story(20), scene_name="yard", fps=120.0)  # 40 s at 120 fps x 5 joints: 24,000
    with pytest.raises(GatewayError) as refused:
        generate_result(pipeline, spec, limits, Progress(), threading.Event(), max_result_bytes=200_000)
    err = refused.value
    assert err.status == 413 and err.type == "result_too_large" and err.field == "fps", err.message
    assert "200,000" in err.message and "STORYMOTION_MAX_RESULT_BYTES" in err.message
    assert started == []  # refused once planned: no pick, no frame
    # too long at 30 fps as well: the story is named
    with pytest.raises(GatewayError) as refused:
        generate_result(pipeline, spec, limits, Progress(), threading.Event(), max_result_bytes=50_000)
    assert refused.value.field == "story"
    # under the cap it runs
    small = JobSpec(story=story(1), scene_name="yard")
    assert generate_result(pipeline, small, limits, Progress(), threading.Event(), max_result_bytes=50_000).body


def test_real_results_compress_below_the_rate_the_cap_counts_on(real_pipeline) -> None:
    """The bound is measured: a real story's JSON, BVH and GLB, compressed as stored."""
    for fmt in ("json", "bvh", "glb"):
        request = GenerateRequest(story="He walks to the fountain. He waves his right hand. He runs to the gate.",
                                  scene_name="park", format=fmt)
        with real_pipeline.start(request) as generation:
            body = b"".join(ENCODERS[fmt](generation))
            joint_frames = generation.frames_sent * len(generation.skeleton.joint_names)
        stored = len(compress(body))
        assert stored <= expected_stored_bytes(joint_frames), (fmt, stored / joint_frames)
        assert stored / joint_frames > STORED_BYTES_PER_JOINT_FRAME / 3, (fmt, stored / joint_frames)  # not loose
