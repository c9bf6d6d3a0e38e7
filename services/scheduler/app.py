"""Thin HTTP shell over the scheduler domain: POST /v1/plan, GET /healthz, GET /readyz.

Every error is the one envelope of proto.v1.errors (runtime/stage_errors.py); a malformed
scene is an `invalid_scene` there too, as the domain calls it. Planning runs under the gateway's
request deadline (runtime/stage_deadline.py): past it, 503 deadline_exceeded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Request

from motioncore import budget
from proto.v1.cast import CastPlan
from proto.v1.common import ErrorEnvelope
from proto.v1.errors import StageError, validation_error
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Plan, PlanRequest
from proto.v1.plan_input import PlanInputRequest
from runtime import stage_deadline
from runtime.stage_deadline import request_deadline
from runtime.stage_errors import install_error_handlers
from services.scheduler.domain import Scheduler
from services.scheduler.domain.open_vocabulary import lazy_encoder_matcher
from services.scheduler.domain.plan_input import plan_from_input
from services.scheduler.settings import SchedulerSettings

_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorEnvelope} for code in (400, 413, 422, 500)
}


def _invalid_request(errors: Sequence[Mapping[str, Any]]) -> StageError:
    err = validation_error(errors)
    if err.field is not None and (err.field == "scene" or err.field.startswith(("scene.", "scene["))):
        err.type = "invalid_scene"
    return err


def get_scheduler(request: Request) -> Scheduler:
    """The app's one Scheduler (created at start-up; it caches scene graphs)."""
    return request.app.state.scheduler


SchedulerDep = Annotated[Scheduler, Depends(get_scheduler)]
DeadlineDep = Annotated[float | None, Depends(request_deadline)]  # the gateway's, proto.v1.deadline


def create_app(scheduler: Scheduler | None = None,
               settings: SchedulerSettings | None = None) -> FastAPI:
    """The app; the Scheduler (with its scene-graph cache) is built once and injected."""
    app = FastAPI(title="StoryMotion scheduler", version="v1")
    app.state.scheduler = scheduler or Scheduler(settings, caption_matcher=lazy_encoder_matcher())

    install_error_handlers(app, _invalid_request, stage="scheduler")
    stage_deadline.install(app)  # the gateway's deadline counts from arrival (proto.v1.deadline)

    # A sync route runs in a worker thread: the budget is entered there, around the whole plan.
    @app.post("/v1/plan", response_model=Plan | CastPlan, responses=_ERRORS)
    def plan(body: PlanRequest, scheduler: SchedulerDep, end: DeadlineDep) -> Plan | CastPlan:
        """A Plan for a story of one character; a CastPlan (kind 'cast') for several."""
        scene = body.scene if body.scene is not None else open_floor_scene()
        with budget.until(end):
            budget.check("planning the story")
            # a stand-in scheduler (tests) without plan_story plans one character
            planner = getattr(scheduler, "plan_story", None) or scheduler.plan
            return planner(body.story, scene, body.backend, body.vocabulary, body.gait_speeds)

    @app.post("/v1/plan/input", response_model=Plan, responses=_ERRORS)
    def plan_input(body: PlanInputRequest, scheduler: SchedulerDep, end: DeadlineDep) -> Plan:
        with budget.until(end):
            budget.check("timing the plan")
            return plan_from_input(scheduler, body.plan, body.scene, body.vocabulary, body.gait_speeds)

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz")
    def readyz(scheduler: SchedulerDep) -> dict:
        return {"status": "ready", "llm_configured": bool(scheduler.settings.llm_url)}

    return app
