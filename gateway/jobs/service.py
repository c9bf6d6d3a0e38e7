"""Submitting jobs: idempotency, the per-key active-job limit, enqueueing on arq.

A job is first recorded (gateway.jobs.store), then enqueued on arq under the same id (arq
refuses a second job with an id it holds). A submission that reuses an idempotency key gets
the recorded job back; if that job is still queued it is enqueued again, which arq ignores
when it already holds it — so a gateway that died between the two steps is healed by the
client's retry, and no accepted job is left without a queue entry.
"""

from __future__ import annotations

import time

from arq.connections import ArqRedis

from gateway.errors import GatewayError
from gateway.jobs import keys
from gateway.jobs.settings import JobsSettings
from gateway.jobs.store import JobRecord, JobStore, job_id_for, request_hash
from gateway.jobs.worker import JOB_FUNCTION
from gateway.security.limits import Limits, check_batch
from proto.v1.common import ErrorBody
from proto.v1.jobs import JobSpec, JobStatus


class TooManyJobs(GatewayError):
    status = 429
    type = "too_many_jobs"

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message, field=None)
        self.retry_after_s = retry_after_s


class JobService:
    def __init__(self, redis: ArqRedis, settings: JobsSettings, limits: Limits, max_active_per_key: int) -> None:
        self.redis = redis
        self.settings = settings
        self.limits = limits
        self.max_active = max_active_per_key
        self.store = JobStore(redis, settings.result_ttl_s, settings.active_ttl_s(), settings.max_stored_bytes_per_key)

    async def enqueue(self, job_id: str) -> None:
        await self.redis.enqueue_job(JOB_FUNCTION, job_id, _job_id=job_id, _expires=self.settings.queue_expiry_s)

    async def check_quota(self, owner: str, njobs: int) -> None:
        """TooManyJobs (429) when `njobs` more would pass the key's active-job limit: checked
        before anything is recorded (the workers plan the stories), and again
        atomically as each job is recorded."""
        # redis-py types a command for its sync and asyncio clients at once (Awaitable[T] | T)
        active = await self.redis.scard(keys.active_jobs(owner))  # type: ignore[misc]
        if active + njobs > self.max_active:  # some may have expired unrun (their records' TTL)
            active = await self.store.prune_active(owner)
        if active + njobs > self.max_active:
            raise TooManyJobs(f"this API key has {active} jobs queued or running and asks for {njobs} more; "
                              f"the limit is {self.max_active}", retry_after_s=30)

    async def submit(self, owner: str, specs: list[JobSpec]) -> list[tuple[JobRecord, bool]]:
        """Record and enqueue each spec, in order; (record, created) per spec."""
        check_batch(len(specs), self.limits)  # the stories themselves: gateway.validation, in the route
        seen: dict[str, int] = {}
        for i, spec in enumerate(specs):
            if spec.idempotency_key is not None:
                if spec.idempotency_key in seen:
                    raise GatewayError(f"idempotency_key {spec.idempotency_key!r} is given twice in the batch",
                                       field=f"batch[{i}].idempotency_key", status=422,
                                       type="duplicate_idempotency_key")
                seen[spec.idempotency_key] = i
        await self.check_quota(owner, len(specs))
        out: list[tuple[JobRecord, bool]] = []
        for i, spec in enumerate(specs):
            job_id = job_id_for(owner, spec.idempotency_key)
            code, record = await self.store.create(owner, spec, job_id, active_limit=self.max_active)
            if code == -1:
                raise TooManyJobs(f"this API key reached its limit of {self.max_active} jobs queued or running "
                                  f"after {i} of {len(specs)} jobs of the batch", retry_after_s=30)
            if code == 0:
                if record.get("owner") != owner or record.get("request_hash") != request_hash(spec):
                    raise GatewayError(
                        f"idempotency_key {spec.idempotency_key!r} was used for a different request "
                        f"(job {record['id']}); use a new key", field="idempotency_key", status=409,
                        type="idempotency_conflict")
                if record.get("status") == JobStatus.queued.value:
                    await self.enqueue(job_id)
                out.append((record, False))
                continue
            await self.enqueue(job_id)
            out.append((record, True))
        return out

    async def reconcile(self, record: JobRecord) -> JobRecord:
        """A job still 'queued' after arq's queue expiry was dropped by arq unrun: record it as failed."""
        if record.get("status") != JobStatus.queued.value:
            return record
        if time.time() - float(record["created_at"]) < self.settings.queue_expiry_s + 60:
            return record
        error = ErrorBody(type="expired", field=None,
                          message=f"no worker started the job within {self.settings.queue_expiry_s} s")
        await self.store.finish(record["id"], JobStatus.failed, owner=record["owner"], error=error)
        return await self.store.get(record["id"]) or record
