"""Loading the pipeline's stages once for an evaluation run (embedded, in this process)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from motiondb import MotionDatabase, open_database
from motiondb.settings import DatabaseSettings

log = logging.getLogger("storymotion.eval")


@dataclass
class EvalStages:
    db: MotionDatabase
    scheduler: object  # services.scheduler.domain.Scheduler
    matcher: object  # services.retrieval.domain.MotionMatcher
    blender: object  # services.blender.domain.Blender


def load_stages(db_dir: Path | None = None) -> EvalStages:
    from services.blender.domain import load_blender
    from services.blender.settings import BlenderSettings
    from services.retrieval.domain import load_matcher
    from services.retrieval.settings import RetrievalSettings
    from services.scheduler.domain import Scheduler

    t0 = time.perf_counter()
    db = open_database(db_dir or DatabaseSettings().db_dir)
    stages = EvalStages(
        db=db,
        scheduler=Scheduler(),
        matcher=load_matcher(db, RetrievalSettings()),
        blender=load_blender(db, BlenderSettings()),
    )
    log.info("stages loaded in %.1f s", time.perf_counter() - t0)
    return stages
