"""GET /healthz (the process is up) and GET /readyz (the stages answer)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool

from gateway.errors import ERROR_RESPONSES, StageUnavailable
from gateway.routes.deps import PipelineDep

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str = Field(description="'ok'.")


class Readiness(BaseModel):
    status: str = Field(description="'ok' when every stage is ready.")
    mode: str = Field(description="'embedded' or 'distributed'.")
    db_version: str = Field(description="Content hash of the motion database.")
    active_generations: int = Field(description="Generations streaming now.")


@router.get("/healthz", response_model=Health, operation_id="healthz")
async def healthz() -> Health:
    return Health(status="ok")


@router.get("/readyz", response_model=Readiness, operation_id="readyz", responses={503: ERROR_RESPONSES[503]})
async def readyz(request: Request, pipeline: PipelineDep) -> Readiness:
    settings = request.app.state.settings
    for stage in pipeline.stages.all():
        if not await run_in_threadpool(stage.ready):
            raise StageUnavailable(stage.name, "not ready", settings.retry_after_s)
    return Readiness(
        status="ok",
        mode=settings.gateway_mode,
        db_version=pipeline.db.version,
        active_generations=pipeline.counters.active,
    )
