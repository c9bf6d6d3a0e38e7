"""`storymotion worker`: an arq worker that runs generation jobs from the shared Redis.

The process loads the pipeline (database, FAISS index, text model, torch model) once, before
it touches the queue, and never forks: arq runs jobs as asyncio tasks in this process, and
each job's CPU work runs in a thread. Scale with more worker processes (one job each by
default), on any number of machines sharing the Redis.

At-least-once: arq removes a job from its queue only when the job function returns. A worker
killed mid-job leaves the job's in-progress key behind; when it expires (job timeout + 10 s
after the start) another worker runs the job again, as attempt 2, from the beginning; the
record keeps the job id, so the caller notices nothing but the delay. SIGTERM / SIGINT stop the
worker cleanly: running jobs are cancelled and put back on the queue at once.
"""

from __future__ import annotations

import asyncio
import importlib
import logging
import os
import signal
import socket
import threading
import time
import uuid
from dataclasses import dataclass

from arq import Retry
from arq.worker import Worker, func
from pydantic import ValidationError
from redis.exceptions import RedisError

from gateway.errors import GatewayError, StageUnavailable, error_body
from gateway.jobs import keys
from gateway.jobs.connection import make_redis, redis_settings
from gateway.jobs.runner import JobCancelled, Progress, generate_result, stored_result_cap
from gateway.jobs.settings import JobsSettings
from gateway.jobs.store import JobStore, ResultQuotaExceeded, compress
from gateway.security.limits import Limits
from proto.v1.common import ErrorBody
from proto.v1.jobs import JobStatus

log = logging.getLogger("storymotion.worker")

JOB_FUNCTION = "generate"  # the arq function name jobs are enqueued under


@dataclass
class WorkerState:
    pipeline: object  # gateway.pipeline.orchestrator.Pipeline
    store: JobStore
    settings: JobsSettings
    limits: Limits
    worker_id: str


def new_worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:6]}"


async def run_job(ctx: dict, job_id: str) -> str:
    """The arq job function: run job `job_id` unless it is already final; returns its status.

    arq drops a job whose function outlives arq's timeout (no retry), so this always ends
    first: the generation has its own deadline (timeout - 3 s, then the job is 'failed'),
    and if Redis stalls the job past timeout - 1 s it is handed back to arq with Retry.
    """
    settings = ctx["state"].settings
    try:
        return await asyncio.wait_for(_run_job(ctx, job_id), max(1.0, settings.job_timeout_s - 1.0))
    except TimeoutError:
        log.warning("job %s: Redis too slow to finish within the job timeout; handing it back to the queue", job_id)
        raise Retry(defer=1) from None


async def _best_effort(awaitable, timeout: float = 2.0):  # noqa: ANN001, ANN202
    try:
        return await asyncio.wait_for(awaitable, timeout)
    except (TimeoutError, RedisError, OSError) as exc:
        log.warning("Redis write skipped (%s)", type(exc).__name__)
        return None


async def _run_job(ctx: dict, job_id: str) -> str:
    state: WorkerState = ctx["state"]
    store, settings = state.store, state.settings
    record = await store.get(job_id)
    if record is None:
        log.warning("job %s: no record (expired?); dropped", job_id)
        return "gone"
    if record.status.terminal:
        return record.status.value
    owner = record["owner"]
    attempt = int(ctx.get("job_try", 1))
    if attempt > settings.max_tries:
        error = ErrorBody(type="worker_lost", message=f"the job was started {attempt - 1} times and its worker "
                          "stopped each time; it is not tried again", field=None)
        await store.finish(job_id, JobStatus.failed, owner=owner, error=error)
        return JobStatus.failed.value
    try:
        spec = record.spec()
    except ValidationError as exc:
        # A record this gateway would refuse now (e.g. NaN stored as null by an older one): a
        # final failure with the reason, never a job left 'running' against the key's limit.
        _, body, _ = error_body(exc)
        error = ErrorBody(type="invalid_job_request", field=body.field,
                          message=f"the job's stored request is invalid ({body.message}); submit it again")
        log.warning("job %s: %s", job_id, error.message)
        await store.finish(job_id, JobStatus.failed, owner=owner, error=error)
        return JobStatus.failed.value
    started = await store.start(job_id, state.worker_id, attempt)
    if started is not JobStatus.running:
        return started.value if started else "gone"
    log.info("job %s: attempt %d on %s", job_id, attempt, state.worker_id)

    progress, cancel = Progress(), threading.Event()
    thread = asyncio.ensure_future(
        asyncio.to_thread(generate_result, state.pipeline, spec, state.limits, progress, cancel,
                          settings.max_result_bytes))
    # The generation's own deadline, inside arq's: a job that runs too long is recorded as failed.
    deadline = time.monotonic() + max(1.0, settings.job_timeout_s - 3.0)
    try:
        while not thread.done():
            await asyncio.wait({thread}, timeout=settings.progress_interval_s)
            now_status = await _best_effort(store.progress(job_id, state.worker_id, progress.pct))
            if now_status is not None and now_status != JobStatus.running.value:
                cancel.set()  # deleted (cancelled) by its owner
            if time.monotonic() > deadline:
                cancel.set()
                await asyncio.wait({thread}, timeout=5)
                error = ErrorBody(type="job_timeout", field=None,
                                  message=f"the job ran longer than {settings.job_timeout_s} s")
                await store.finish(job_id, JobStatus.failed, owner=owner, error=error, worker=state.worker_id)
                return JobStatus.failed.value
        outcome = thread.result()
    except asyncio.CancelledError:
        # Worker shutdown (arq puts the job back on the queue) or run_job's Redis timeout (Retry).
        cancel.set()
        await _best_effort(store.requeue(job_id, state.worker_id), 1.0)
        raise
    except JobCancelled:
        log.info("job %s: stopped (cancelled by its owner)", job_id)
        return JobStatus.cancelled.value
    except StageUnavailable as exc:
        log.warning("job %s: %s; retrying in %d s", job_id, exc.message, exc.retry_after_s)
        raise Retry(defer=exc.retry_after_s) from exc
    except GatewayError as exc:
        _, body, _ = error_body(exc)
        await store.finish(job_id, JobStatus.failed, owner=owner, error=body, worker=state.worker_id)
        return JobStatus.failed.value
    except Exception as exc:  # noqa: BLE001 - recorded on the job, logged here
        status, body, _ = error_body(exc)  # logs unknown ones
        await store.finish(job_id, JobStatus.failed, owner=owner, error=body, worker=state.worker_id)
        return JobStatus.failed.value
    packed = await asyncio.to_thread(compress, outcome.body)
    cap = stored_result_cap(state.pipeline, state.limits, settings.max_result_bytes)
    if len(packed) > cap:  # compressed worse than expected (gateway.jobs.result_size)
        error = ErrorBody(type="result_too_large", field=None,
                          message=f"the result is {len(packed):,} bytes compressed; stored job results are kept up "
                          f"to {cap:,} bytes (STORYMOTION_MAX_RESULT_BYTES; ask for a lower fps, or split the story)")
        await store.finish(job_id, JobStatus.failed, owner=owner, error=error, worker=state.worker_id)
        return JobStatus.failed.value
    try:
        final = await store.finish(job_id, JobStatus.complete, owner=owner, report=outcome.report,
                                   results={spec.format: packed}, compressed=True, worker=state.worker_id)
    except ResultQuotaExceeded:
        error = ErrorBody(type="results_quota_exceeded", field=None,
                          message=f"this API key's stored results would pass {settings.max_stored_bytes_per_key:,} "
                          "bytes with this one: delete finished jobs (DELETE /v1/jobs/{id}) or wait for them to "
                          "expire, then submit it again")
        await store.finish(job_id, JobStatus.failed, owner=owner, error=error, worker=state.worker_id)
        return JobStatus.failed.value
    log.info("job %s: %s (%d frames, %.1f s of motion)", job_id, final.value if final else "gone",
             outcome.report.nframes, outcome.report.duration_s)
    return final.value if final else "gone"


def make_worker(state: WorkerState, url: str) -> Worker:
    s = state.settings
    return Worker(
        # arq's own retry limit is above ours, so that run_job records the final failure itself.
        functions=[func(run_job, name=JOB_FUNCTION, timeout=s.job_timeout_s, max_tries=s.max_tries + 1)],
        redis_settings=redis_settings(url, retries=40),
        handle_signals=False,
        max_jobs=s.worker_max_jobs,
        job_timeout=s.job_timeout_s,
        keep_result=60,
        poll_delay=s.worker_poll_s,
        max_tries=s.max_tries + 1,
        health_check_interval=10,
        ctx={"state": state},
        retry_jobs=True,
    )


def load_pipeline(settings: JobsSettings):  # noqa: ANN201 - gateway Pipeline
    """The pipeline the jobs run on, built once (models loaded here, before any job)."""
    if settings.worker_pipeline_factory:
        module, _, name = settings.worker_pipeline_factory.partition(":")
        return getattr(importlib.import_module(module), name)()
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings

    return build_pipeline(GatewaySettings())


async def serve(state: WorkerState, url: str, stop: asyncio.Event) -> None:
    """Run arq workers until `stop` is set; a lost Redis connection makes a new one (backoff)."""
    backoff = 0.5
    while not stop.is_set():
        worker = make_worker(state, url)
        main = asyncio.ensure_future(worker.main())
        stopper = asyncio.ensure_future(stop.wait())
        try:
            await asyncio.wait({main, stopper}, return_when=asyncio.FIRST_COMPLETED)
            if main.done() and not main.cancelled():
                main.result()  # raises what stopped it
                backoff = 0.5
        except (TimeoutError, RedisError, OSError) as exc:
            log.warning("worker lost Redis (%s: %s); reconnecting in %.1f s", type(exc).__name__, exc, backoff)
        finally:
            stopper.cancel()
            worker.handle_sig(signal.SIGTERM)  # cancels the running jobs (arq re-queues them)
            main.cancel()
            try:
                await asyncio.gather(main, *worker.tasks.values(), return_exceptions=True)
                if worker._pool is not None:  # Worker.close() needs Redis up; do it by hand
                    await asyncio.wait_for(worker.pool.aclose(close_connection_pool=True), 5)
            except (TimeoutError, RedisError, OSError):
                pass
        if not stop.is_set():
            try:
                await asyncio.wait_for(stop.wait(), backoff)
            except TimeoutError:
                pass
            backoff = min(backoff * 2, 5.0)


async def heartbeat(redis, worker_id: str, health_file: str | None, stop: asyncio.Event) -> None:  # noqa: ANN001
    """Readiness for supervisors: a Redis key per live worker (TTL 15 s) and, if asked, a file's mtime."""
    while not stop.is_set():
        try:
            await redis.set(keys.worker(worker_id), str(time.time()), ex=keys.WORKER_TTL_S, )
            if health_file:
                with open(health_file, "w") as f:
                    f.write(worker_id)
        except (RedisError, OSError) as exc:
            log.debug("heartbeat failed: %s", exc)
        try:
            await asyncio.wait_for(stop.wait(), keys.WORKER_TTL_S / 3)
        except TimeoutError:
            pass
    try:
        await redis.delete(keys.worker(worker_id))
    except (RedisError, OSError):
        pass


def run_worker(settings: JobsSettings | None = None, limits: Limits | None = None) -> None:
    """Blocking entry point of `storymotion worker`."""
    from gateway.security.settings import SecuritySettings

    settings = settings or JobsSettings()
    if settings.redis_url is None:
        raise SystemExit("storymotion worker needs STORYMOTION_REDIS_URL (e.g. redis://127.0.0.1:6379/0)")
    limits = limits or Limits.from_settings(SecuritySettings())
    t0 = time.perf_counter()
    pipeline = load_pipeline(settings)
    worker_id = new_worker_id()
    log.info("worker %s: pipeline loaded in %.1f s; job timeout %d s (a dead worker's job is re-run after %d s)",
             worker_id, time.perf_counter() - t0, settings.job_timeout_s, settings.job_timeout_s + 10)

    async def main() -> None:
        redis = make_redis(settings.redis_url, retries=40)  # type: ignore[arg-type]
        store = JobStore(redis, settings.result_ttl_s, settings.active_ttl_s(), settings.max_stored_bytes_per_key)
        state = WorkerState(pipeline, store, settings, limits, worker_id)
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        beat = asyncio.ensure_future(heartbeat(redis, worker_id, settings.worker_health_file, stop))
        try:
            await serve(state, settings.redis_url, stop)  # type: ignore[arg-type]
        finally:
            stop.set()
            await asyncio.wait({beat}, timeout=3)
            beat.cancel()
            await redis.aclose()
            close = getattr(getattr(pipeline, "stages", None), "close", None)
            if close is not None:
                close()
        log.info("worker %s stopped", worker_id)

    asyncio.run(main())
