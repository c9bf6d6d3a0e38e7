"""Batch jobs: POST/GET /v1/jobs, GET/DELETE /v1/jobs/{id}, GET /v1/jobs/{id}/result, GET /v1/jobs/{id}/events.

Every job belongs to the API key that submitted it: another key gets 404 (as for a job that
does not exist: ids of other keys' jobs are not confirmed), and the listing
shows the caller's jobs only. Jobs and results are kept STORYMOTION_RESULT_TTL_S (default
24 h) after they finish, then they are gone (404).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from fastapi.responses import JSONResponse, StreamingResponse
from redis.exceptions import RedisError
from starlette.concurrency import run_in_threadpool

from gateway.errors import ERROR_RESPONSES, GatewayError, NotFound, StageUnavailable, error_response
from gateway.formats import get_format, openapi_content, sse_content
from gateway.jobs.runner import to_request
from gateway.jobs.service import JobService, TooManyJobs
from gateway.jobs.store import JobRecord
from gateway.pipeline.deadline import stage_deadline
from gateway.routes.deps import get_pipeline
from gateway.security.keys import OPEN_KEY_ID, Principal
from gateway.security.limits import Limits, check_batch
from gateway.validation import check_submission
from proto.v1.common import ErrorEnvelope
from proto.v1.gateway import GenerateResult
from proto.v1.jobs import JobCreate, JobCreateBatch, JobCreated, JobEvent, JobList, JobPublic, JobSpec, JobStatus

router = APIRouter(prefix="/v1", tags=["jobs"])

JobId = Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9]+$", description="Job id.")]


def _err(code: int, description: str) -> dict:
    return {"model": ErrorEnvelope, "description": description}


RESPONSES: dict[int | str, dict] = {
    401: _err(401, "No API key, or an unknown one"),
    404: _err(404, "No such job of this API key (unknown, expired, or another key's)"),
    422: ERROR_RESPONSES[422],
    429: _err(429, "Rate, stream or job limit of this API key reached; see Retry-After"),
    501: _err(501, "This gateway has no job queue (STORYMOTION_REDIS_URL is not set): jobs are off here"),
    503: _err(503, "Redis (the job queue) is unavailable; see Retry-After"),
}


def _responses(*codes: int, **extra: dict) -> dict[int | str, dict]:
    out: dict[int | str, dict] = {c: RESPONSES[c] for c in (*codes, 501)}
    out.update({int(k): v for k, v in extra.items()})
    return out


def principal(request: Request) -> Principal:
    """The caller, as authenticated by gateway.security (the open principal when running open)."""
    p = getattr(request.state, "principal", None)
    return p if p is not None else Principal(key_id=OPEN_KEY_ID, name="open")


async def service(request: Request) -> JobService:
    plugin = getattr(request.app.state, "jobs", None)
    if plugin is None:  # retrying never helps: not a 503
        raise GatewayError("this gateway has no job queue, so batch jobs are off here (its operator turns them on "
                           "with STORYMOTION_REDIS_URL); POST /v1/generate streams the same result",
                           status=501, type="jobs_not_configured")
    return await plugin.service()


PrincipalDep = Annotated[Principal, Depends(principal)]
ServiceDep = Annotated[JobService, Depends(service)]


def _url(request: Request, job_id: str) -> str:
    return f"/v1/jobs/{job_id}/result"


async def _owned(svc: JobService, who: Principal, job_id: str) -> JobRecord:
    record = await _redis(svc.store.get(job_id))
    if record is None or record["owner"] != who.key_id:
        # another key's job is a 404 too, not a 403: its ids are not confirmed to exist
        raise NotFound(f"no job {job_id} (unknown, or expired after its retention time)", field="job_id")
    return await _redis(svc.reconcile(record))


async def _redis(awaitable):  # noqa: ANN001, ANN202
    try:
        return await awaitable
    except RedisError as exc:
        raise StageUnavailable("redis", f"the job queue is unreachable ({type(exc).__name__})", 5) from exc


def _check_specs(pipeline, specs: list[JobSpec], batch: bool, limits: Limits) -> None:  # noqa: ANN001
    """Every story gets the checks that need no planning (gateway.validation.check_submission)
    before any is recorded; the worker plans it, and a story the scheduler refuses is a failed
    job naming the field. The blender's list of methods may be fetched: a hung blender is a 503
    within one deadline."""
    with stage_deadline(getattr(pipeline.settings, "stage_deadline_s", None)):
        for i, spec in enumerate(specs):
            check_submission(pipeline, to_request(spec), limits, prefix=f"batch[{i}]." if batch else "request.")


def _too_many(exc: TooManyJobs) -> Response:
    resp = error_response(exc)
    resp.headers["Retry-After"] = str(exc.retry_after_s)
    return resp


async def charge_per_story(request: Request, who: Principal, nstories: int) -> None:
    """The rate limit counts a batch as one request per story: the security layer charged one
    already, this charges the rest (429 rate_limited + Retry-After, before any planning)."""
    limiter = getattr(request.state, "rate_limiter", None)
    if limiter is None or nstories <= 1:
        return
    decision = await _redis(limiter.hit(who.key_id, cost=float(nstories - 1), need=max(1.0, limiter.burst - 1.0)))
    if not decision.allowed:
        raise GatewayError(f"a batch of {nstories} stories counts as {nstories} requests of this API key's rate limit "
                           f"({limiter.rate_per_s:g} requests/s, burst {limiter.burst}); retry in "
                           f"{decision.retry_after_s} s", status=429, type="rate_limited",
                           retry_after_s=decision.retry_after_s)


@router.post("/jobs", status_code=202, response_model=JobCreated, operation_id="create_jobs",
             responses=_responses(401, 422, 429, 503, **{
                 "404": _err(404, "A job names a scene or rig the server does not hold"),
                 "409": _err(409, "An idempotency key was used before for a different request, or an edit's "
                             "previous result is stale"),
                 "413": _err(413, "Batch, scene or request too large"),
             }))
async def create_jobs(body: JobCreate, request: Request, who: PrincipalDep, svc: ServiceDep) -> Response:
    """Submit one story (`request`) or several (`batch`); each becomes a job run by a worker.

    With `idempotency_key`, submitting again returns the same job (`created: false`), for as
    long as the job is kept: safe to retry after a timeout or a 503.
    """
    specs = body.specs()
    check_batch(len(specs), svc.limits)
    # what the key may spend is settled first; the stories are planned by the workers
    await charge_per_story(request, who, len(specs))
    try:
        await _redis(svc.check_quota(who.key_id, len(specs)))
    except TooManyJobs as exc:
        return _too_many(exc)
    await run_in_threadpool(_check_specs, get_pipeline(request), specs, isinstance(body, JobCreateBatch), svc.limits)
    try:
        submitted = await _redis(svc.submit(who.key_id, specs))
    except TooManyJobs as exc:
        return _too_many(exc)
    out = JobCreated(jobs=[r.public(_url(request, r["id"])) for r, _ in submitted], created=[c for _, c in submitted])
    return JSONResponse(out.model_dump(mode="json"), status_code=202)


@router.get("/jobs", response_model=JobList, operation_id="list_jobs", responses=_responses(401, 422, 429, 503))
async def list_jobs(
    request: Request, who: PrincipalDep, svc: ServiceDep,
    status: Annotated[JobStatus | None, Query(description="Only jobs in this status.")] = None,
    offset: Annotated[int, Query(ge=0, le=1_000_000, description="Jobs to skip.")] = 0,
    limit: Annotated[int, Query(ge=1, le=500, description="Jobs to return.")] = 50,
) -> JobList:
    """The caller's jobs, newest first."""
    total, records = await _redis(svc.store.list(who.key_id, offset, limit, status))
    return JobList(jobs=[r.public(_url(request, r["id"])) for r in records], total=total, offset=offset)


@router.get("/jobs/{job_id}", response_model=JobPublic, operation_id="get_job",
            responses=_responses(401, 404, 422, 429, 503))
async def get_job(job_id: JobId, request: Request, who: PrincipalDep, svc: ServiceDep) -> JobPublic:
    """State, progress (percent), attempts, error and reports of one job."""
    return (await _owned(svc, who, job_id)).public(_url(request, job_id))


@router.delete("/jobs/{job_id}", response_model=JobPublic, operation_id="delete_job",
               responses=_responses(401, 404, 422, 429, 503))
async def delete_job(job_id: JobId, request: Request, who: PrincipalDep, svc: ServiceDep) -> JobPublic:
    """Cancel a job and delete it with its result.

    A queued job never runs; a running one stops within a fraction of a second (its worker
    sees the record gone). The answer is the job as it was, with status 'cancelled' if it had
    not finished; afterwards the job is gone (404) and its idempotency key is free again.
    """
    record = await _owned(svc, who, job_id)
    before = await _redis(svc.store.delete(job_id, record["owner"]))
    if before is None:
        raise NotFound(f"no job {job_id} (deleted meanwhile)", field="job_id")
    if not before.terminal:
        record["status"] = JobStatus.cancelled.value
        record["finished_at"] = repr(time.time())
    return record.public()


@router.get("/jobs/{job_id}/result", response_class=Response, operation_id="get_job_result",
            responses={200: {"description": "The result, in the job's format.",
                             "content": openapi_content(job_results=True), "model": GenerateResult},
                       **_responses(401, 404, 422, 429, 503,
                                    **{"409": _err(409, "The job is not complete (yet)")})})
async def job_result(job_id: JobId, who: PrincipalDep, svc: ServiceDep) -> Response:
    """The result of a complete job: JSON (a GenerateResult, the same as POST /v1/generate with
    format 'json'), BVH or GLB (any format registered as a job result), as the job asked. The
    reports are also in GET /v1/jobs/{id}."""
    record = await _owned(svc, who, job_id)
    status = record.status
    if status is not JobStatus.complete:
        error = record.public().error
        extra = f": {error.message}" if status is JobStatus.failed and error is not None else ""
        raise GatewayError(f"job {job_id} is {status.value}{extra}; the result exists once it is complete",
                           field="job_id", status=409, type="job_not_complete")
    fmt = record.get("format", "json")
    body = await _redis(svc.store.result(job_id, fmt))
    if body is None:
        raise NotFound(f"the result of job {job_id} expired", field="job_id")
    spec = get_format(fmt)
    headers = {"Content-Disposition": f'attachment; filename="{job_id}{spec.suffix}"'} if spec.file else None
    return Response(body, media_type=spec.media_type, headers=headers)


def _event(record: JobRecord) -> tuple[str, str]:
    pub = record.public()
    ev = JobEvent(id=pub.id, status=pub.status, progress_pct=pub.progress_pct, error=pub.error)
    return pub.status.value, ev.model_dump_json()


_SSE_EVENT = {
    "type": "object",
    "description": "One Server-Sent Event: `event` is the status (or 'deleted'), `data` a JobEvent as JSON.",
    "properties": {
        "event": {"type": "string", "enum": [*[s.value for s in JobStatus], "deleted"]},
        "data": {"type": "string", "contentMediaType": "application/json",
                 "contentSchema": {"$ref": "#/components/schemas/JobEvent"}},
        "id": {"type": "string"},
        "retry": {"type": "integer"},
    },
    "required": ["event", "data"],
}


@router.get("/jobs/{job_id}/events", response_class=StreamingResponse, operation_id="get_job_events",
            responses={200: {"description": "Server-Sent Events, one per change of status or progress; the stream "
                             "ends after the final status (or 'deleted').",
                             "content": {"text/event-stream": sse_content(_SSE_EVENT)}},
                       **_responses(401, 404, 422, 429, 503)})
async def job_events(job_id: JobId, request: Request, who: PrincipalDep, svc: ServiceDep) -> StreamingResponse:
    """Progress of one job as it runs (SSE), until it is complete, failed or cancelled."""
    record = await _owned(svc, who, job_id)
    settings = svc.settings

    async def events() -> AsyncIterator[bytes]:
        last: tuple[str, str] | None = None
        current: JobRecord | None = record
        started = time.monotonic()
        last_sent = started
        while time.monotonic() - started < settings.events_max_s:
            if current is None:  # deleted (cancelled) by its owner, or expired
                gone = JobEvent(id=job_id, status=JobStatus.cancelled, progress_pct=0.0, error=None)
                yield f"event: deleted\ndata: {gone.model_dump_json()}\n\n".encode()
                return
            ev = _event(current)
            if ev != last:
                yield f"event: {ev[0]}\ndata: {ev[1]}\n\n".encode()
                last, last_sent = ev, time.monotonic()
                if current.status.terminal:
                    return
            elif time.monotonic() - last_sent > 15:
                yield b": keep-alive\n\n"
                last_sent = time.monotonic()
            await asyncio.sleep(settings.events_poll_s)
            try:
                current = await svc.store.get(job_id)
            except RedisError:
                continue  # Redis restarting: keep the stream, read again

    return StreamingResponse(events(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


__all__ = ["router"]
