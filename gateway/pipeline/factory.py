"""Building the stage clients and the pipeline from settings (loaded once, at start-up)."""

from __future__ import annotations

import logging

from gateway.pipeline.orchestrator import DatabaseView, Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.security.limits import Limits
from gateway.settings import GatewaySettings
from proto.v1.plan import GaitSpeed

log = logging.getLogger("storymotion.gateway")


def open_db(settings: GatewaySettings):  # noqa: ANN201 - motiondb.MotionDatabase
    from motiondb import open_database

    return open_database(settings.db_dir)


def gait_speeds_of(db) -> list[GaitSpeed] | None:  # noqa: ANN001 - MotionDatabase
    """The database's measured gait speeds as wire rows for the scheduler (None for a stand-in
    database without them: the scheduler then uses its built-in speeds)."""
    table = getattr(db, "gait_speeds", None)
    if not isinstance(table, dict):
        return None
    return [GaitSpeed.model_validate(row) for row in table.get("rows", [])]


def embedded_stages(db, settings: GatewaySettings) -> Stages:  # noqa: ANN001 - MotionDatabase
    """Every stage in this process, sharing one opened database."""
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from services.blender.domain import CheckpointError, load_blender
    from services.blender.settings import BlenderSettings
    from services.retrieval.domain import load_matcher
    from services.retrieval.settings import RetrievalSettings
    from services.scheduler.domain import Scheduler
    from services.scheduler.domain.open_vocabulary import EncoderCaptionMatcher
    from services.scheduler.settings import SchedulerSettings

    log.info("loading the stages in process (database %s)", db.version)
    blender_settings = BlenderSettings(db_dir=settings.db_dir)
    try:
        blender = load_blender(db, blender_settings)
    except CheckpointError as exc:
        # Serve the classical transitions rather than nothing; a request for the model then
        # gets a 4xx naming blend_method.
        log.warning("%s. Until then transitions use the classical blends (inertialization by default)", exc)
        blender = load_blender(db, blender_settings.model_copy(update={"blender_load_model": False}))
    matcher = load_matcher(db, RetrievalSettings(db_dir=settings.db_dir))
    # the scheduler's open vocabulary compares clauses with the captions by retrieval's sentence
    # encoder: one model in the process, loaded on first use by either
    scheduler = Scheduler(SchedulerSettings(), caption_matcher=EncoderCaptionMatcher(matcher.text.model))
    return Stages(
        scheduler=InProcessScheduler(scheduler, gait_speeds_of(db)),
        retrieval=InProcessRetrieval(matcher),
        blender=InProcessBlender(blender),
    )


def http_stages(settings: GatewaySettings, db=None) -> Stages:  # noqa: ANN001 - MotionDatabase
    from gateway.pipeline.http import HttpBlender, HttpRetrieval, HttpScheduler

    return Stages(
        scheduler=HttpScheduler(settings.scheduler_url, settings, gait_speeds=gait_speeds_of(db)),
        retrieval=HttpRetrieval(settings.retrieval_url, settings),
        blender=HttpBlender(settings.blender_url, settings),
    )


def build_pipeline(settings: GatewaySettings, stages: Stages | None = None, db=None,  # noqa: ANN001
                   limits: Limits | None = None) -> Pipeline:
    """The pipeline for `settings.gateway_mode`, or around the given stages (tests), checking
    requests with `limits` (the gateway app's; None: a caller that trusts its input)."""
    db = db if db is not None else open_db(settings)
    if stages is None:
        stages = embedded_stages(db, settings) if settings.gateway_mode == "embedded" else http_stages(settings, db)
    return Pipeline(stages, DatabaseView.from_database(db), settings, SceneStore.from_dir(settings.scenes_dir),
                    limits)
