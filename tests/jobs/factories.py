"""Pipelines for worker processes started by the tests (`STORYMOTION_WORKER_PIPELINE_FACTORY`).

The fake stages of tests/gateway/fakes.py (2 s of motion per sentence), slowed down by
STORYMOTION_TEST_PICK_DELAY_S seconds per pick so a job is reliably caught mid-run.
"""

from __future__ import annotations

import os

from tests.gateway.fakes import FakeMatcher, fake_pipeline


def slow_fake_pipeline():  # gateway Pipeline
    delay = float(os.environ.get("STORYMOTION_TEST_PICK_DELAY_S", "0.2"))
    return fake_pipeline(matcher=FakeMatcher(delay_s=delay))
