"""The production pipeline, built once for an evaluation run (embedded, in this process).

Every evaluated generation goes through the gateway's `Pipeline`, built by the same factory as
`storymotion serve` and `storymotion generate` (gateway.pipeline.factory.build_pipeline with
its in-process stage clients): the scheduler with the database's gait speeds and the open
vocabulary, retrieval, and the blender with its checkpoint (or the classical blends when none
loads), at the gateway's transition length. What evaluation measures is then what a user gets.
The domain objects are read from the pipeline's clients only for what is not a generation:
retrieval's start frames (the seeded start poses) and the blender's own ablation on windows.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval
from gateway.pipeline.orchestrator import Pipeline
from motiondb import MotionDatabase

if TYPE_CHECKING:
    from services.blender.domain import Blender
    from services.retrieval.domain import MotionMatcher

log = logging.getLogger("storymotion.eval")


@dataclass(frozen=True)
class EvalStages:
    db: MotionDatabase  # the database the pipeline opened
    pipeline: Pipeline  # the production pipeline, embedded

    @property
    def matcher(self) -> MotionMatcher:
        retrieval = self.pipeline.stages.retrieval
        if not isinstance(retrieval, InProcessRetrieval):
            raise TypeError(f"evaluation needs the embedded pipeline; its retrieval is {type(retrieval).__name__}")
        return retrieval.matcher  # type: ignore[no-any-return]

    @property
    def blender(self) -> Blender:
        blender = self.pipeline.stages.blender
        if not isinstance(blender, InProcessBlender):
            raise TypeError(f"evaluation needs the embedded pipeline; its blender is {type(blender).__name__}")
        return blender.blender  # type: ignore[no-any-return]

    @property
    def methods(self) -> list[str]:
        """The blend methods the pipeline's blender offers (pmt only with its checkpoint)."""
        return list(self.blender.methods)


def load_stages(db_dir: Path | None = None, db: MotionDatabase | None = None) -> EvalStages:
    """The production factory's embedded pipeline around `db` (default: opened from `db_dir`,
    else the gateway's STORYMOTION_DB_DIR)."""
    from gateway.pipeline.factory import build_pipeline, open_db
    from gateway.settings import GatewaySettings

    t0 = time.perf_counter()
    path = db.path if db is not None else db_dir
    settings = GatewaySettings(gateway_mode="embedded")
    if path is not None:
        settings = GatewaySettings(gateway_mode="embedded", db_dir=path)
    db = db if db is not None else open_db(settings)
    stages = EvalStages(db=db, pipeline=build_pipeline(settings, db=db))
    log.info("pipeline built in %.1f s", time.perf_counter() - t0)
    return stages


def default_blend_method(stages: EvalStages) -> str:
    """pmt, or inertialization while no trained model is loaded (as `storymotion generate`)."""
    from gateway.validation import default_blend_method as pipeline_default

    return pipeline_default(stages.pipeline)
