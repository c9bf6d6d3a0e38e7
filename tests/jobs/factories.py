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


def scheduler_pipeline():  # gateway Pipeline
    """The real scheduler (it checks scenes and plans stories) on the fake matcher and blender:
    a worker that refuses what the service's scheduler refuses."""
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.scenes import SceneStore
    from gateway.settings import GatewaySettings
    from services.scheduler.domain import Scheduler
    from tests.gateway.fakes import SCENE, FakeBlender, fake_db, gateway_limits

    stages = Stages(InProcessScheduler(Scheduler()), InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
    return Pipeline(stages, fake_db(), GatewaySettings(), SceneStore({"yard": SCENE}), gateway_limits())
