"""Job records in Redis: create (idempotent), read, state transitions, results, listing.

Every state change is one Lua script, so that a cancel racing a worker's completion, or two
gateways racing on one idempotency key, leave exactly one outcome. A record has no TTL while
active; once final it and its results expire after `result_ttl_s` (documented in the README).
Key names: gateway.jobs.keys.
"""

from __future__ import annotations

import hashlib
import json
import time
import uuid
import zlib

from redis.asyncio import Redis

from gateway.jobs import keys
from proto.v1.common import ErrorBody
from proto.v1.gateway import JOB_RESULT_FORMATS
from proto.v1.jobs import JobPublic, JobReport, JobSpec, JobStatus

# Fields of the job hash. `request` is the JobSpec JSON; `request_hash` its sha256 (an
# idempotency key reused with a different request is a 409); `error` / `report` JSON or "".
FIELDS = ("id", "owner", "status", "progress", "format", "idempotency_key", "request", "request_hash",
          "created_at", "started_at", "finished_at", "expires_at", "attempts", "worker", "error", "report")
ACTIVE = (JobStatus.queued.value, JobStatus.running.value)
LIST_PAGE = 200  # records read at once by a listing filtered by status
_List = list  # `list` is a JobStore method's name inside the class

# KEYS: job, owner zset, active set. ARGV: active limit, created, owner ttl, active-record ttl
# (0: none), then field/value pairs.
# -> {1, ""} created; {0, ""} exists; {-1, ""} over the active-job limit.
_CREATE = """
if redis.call('EXISTS', KEYS[1]) == 1 then return 0 end
local limit = tonumber(ARGV[1])
if limit >= 0 and redis.call('SCARD', KEYS[3]) >= limit then return -1 end
redis.call('HSET', KEYS[1], unpack(ARGV, 5))
if tonumber(ARGV[4]) > 0 then redis.call('EXPIRE', KEYS[1], ARGV[4]) end
redis.call('ZADD', KEYS[2], ARGV[2], redis.call('HGET', KEYS[1], 'id'))
redis.call('EXPIRE', KEYS[2], ARGV[3])
redis.call('SADD', KEYS[3], redis.call('HGET', KEYS[1], 'id'))
return 1
"""

# KEYS: job. ARGV: now, worker, attempt, active-record ttl (0: none). -> the status after the
# call (running if it started).
_START = """
local s = redis.call('HGET', KEYS[1], 'status')
if not s then return false end
if s ~= 'queued' and s ~= 'running' then return s end
redis.call('HSET', KEYS[1], 'status', 'running', 'started_at', ARGV[1], 'worker', ARGV[2],
           'attempts', ARGV[3], 'progress', '0')
if tonumber(ARGV[4]) > 0 then redis.call('EXPIRE', KEYS[1], ARGV[4]) end
return 'running'
"""

# KEYS: job. ARGV: progress, worker. Only the worker running the job moves it, only forward.
# -> the status, 'gone' if deleted (a worker stops on anything but 'running').
_PROGRESS = """
local s = redis.call('HGET', KEYS[1], 'status')
if not s then return 'gone' end
if s == 'running' and redis.call('HGET', KEYS[1], 'worker') == ARGV[2] then
  if tonumber(ARGV[1]) > tonumber(redis.call('HGET', KEYS[1], 'progress') or '0') then
    redis.call('HSET', KEYS[1], 'progress', ARGV[1])
  end
end
return s
"""

# KEYS: job. ARGV: worker. A running job of this worker goes back to 'queued' (worker shutdown).
_REQUEUE = """
if redis.call('HGET', KEYS[1], 'status') == 'running' and redis.call('HGET', KEYS[1], 'worker') == ARGV[1] then
  redis.call('HSET', KEYS[1], 'status', 'queued', 'worker', '')
  return 1
end
return 0
"""

# KEYS: job, active set, owner zset, stored-results zset, stored-sizes hash, then result keys.
# -> the status it had (false if none).
_DELETE = """
local s = redis.call('HGET', KEYS[1], 'status')
if not s then return false end
local id = redis.call('HGET', KEYS[1], 'id')
redis.call('DEL', KEYS[1])
redis.call('SREM', KEYS[2], id)
redis.call('ZREM', KEYS[3], id)
for i = 6, #KEYS do
  redis.call('DEL', KEYS[i])
  redis.call('ZREM', KEYS[4], KEYS[i])
  redis.call('HDEL', KEYS[5], KEYS[i])
end
return s
"""

# KEYS: job, active set, stored-results zset, stored-sizes hash, then result keys. ARGV: new
# status, now, ttl, error, report, progress, only_if_worker ('' = any), the owner's limit of
# stored result bytes (-1: none), then result values. -> the status after the call, or
# 'over_quota' (nothing changed) when the results would pass the owner's limit: the results
# of its complete jobs still kept, in bytes, are summed here (expired ones dropped first).
_FINISH = """
local s = redis.call('HGET', KEYS[1], 'status')
if not s then return false end
if s ~= 'queued' and s ~= 'running' then return s end
if ARGV[7] ~= '' and redis.call('HGET', KEYS[1], 'worker') ~= ARGV[7] then return s end
local ttl = tonumber(ARGV[3])
local now = tonumber(ARGV[2])
local limit = tonumber(ARGV[8])
if #KEYS >= 5 then
  local expired = redis.call('ZRANGEBYSCORE', KEYS[3], '-inf', now)
  for _, k in ipairs(expired) do redis.call('HDEL', KEYS[4], k) end
  redis.call('ZREMRANGEBYSCORE', KEYS[3], '-inf', now)
  if limit >= 0 then
    local used = 0
    for _, v in ipairs(redis.call('HVALS', KEYS[4])) do used = used + tonumber(v) end
    local new = 0
    for i = 5, #KEYS do new = new + string.len(ARGV[4 + i]) end
    if used + new > limit then return 'over_quota' end
  end
end
redis.call('HSET', KEYS[1], 'status', ARGV[1], 'finished_at', ARGV[2], 'expires_at', tostring(now + ttl),
           'error', ARGV[4], 'report', ARGV[5])
if ARGV[6] ~= '' then redis.call('HSET', KEYS[1], 'progress', ARGV[6]) end
redis.call('EXPIRE', KEYS[1], ttl)
redis.call('SREM', KEYS[2], redis.call('HGET', KEYS[1], 'id'))
for i = 5, #KEYS do
  redis.call('SET', KEYS[i], ARGV[4 + i], 'EX', ttl)
  redis.call('ZADD', KEYS[3], now + ttl, KEYS[i])
  redis.call('HSET', KEYS[4], KEYS[i], string.len(ARGV[4 + i]))
end
if #KEYS >= 5 then
  redis.call('EXPIRE', KEYS[3], ttl + 60)
  redis.call('EXPIRE', KEYS[4], ttl + 60)
end
return ARGV[1]
"""


def job_id_for(owner: str, idempotency_key: str | None) -> str:
    """A caller's idempotency key -> the job id (the same key always names the same job)."""
    if idempotency_key is None:
        return "j" + uuid.uuid4().hex
    digest = hashlib.sha256(f"{owner}\x00{idempotency_key}".encode()).hexdigest()
    return "k" + digest[:32]


def request_hash(spec: JobSpec) -> str:
    body = spec.model_dump(mode="json", exclude={"idempotency_key"})
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def compress(result: bytes) -> bytes:
    """A result as stored (zlib level 6; JSON and BVH shrink 4-6x)."""
    return zlib.compress(result, 6)


def _s(v: object) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


class JobRecord(dict):
    """The decoded hash of one job (str -> str)."""

    @property
    def status(self) -> JobStatus:
        return JobStatus(self["status"])

    def spec(self) -> JobSpec:
        return JobSpec.model_validate_json(self["request"])

    def public(self, result_url: str | None = None) -> JobPublic:
        def num(name: str) -> float | None:
            v = self.get(name, "")
            return float(v) if v not in ("", None) else None

        status = self.status
        return JobPublic(
            id=self["id"], status=status, progress_pct=min(100.0, max(0.0, float(self.get("progress") or 0))),
            format=self.get("format", "json"), idempotency_key=self.get("idempotency_key") or None,  # type: ignore[arg-type]
            created_at=float(self["created_at"]), started_at=num("started_at"), finished_at=num("finished_at"),
            expires_at=num("expires_at"), attempts=int(self.get("attempts") or 0),
            error=ErrorBody.model_validate_json(self["error"]) if self.get("error") else None,
            report=JobReport.model_validate_json(self["report"]) if self.get("report") else None,
            result_url=result_url if status is JobStatus.complete else None,
        )


class ResultQuotaExceeded(Exception):
    """The results would pass their owner's total of stored result bytes (nothing was stored)."""


class JobStore:
    """Job records on one Redis connection pool (handed in; one per process).

    active_ttl_s: seconds a queued or running record lives at most (refreshed when it starts;
    None: for ever), so that Redis is not filled by jobs no worker takes; max_stored_bytes_per_key:
    the bytes of the results one key may have stored at once (None: no limit)."""

    def __init__(self, redis: Redis, result_ttl_s: int, active_ttl_s: int | None = None,
                 max_stored_bytes_per_key: int | None = None) -> None:
        self.redis = redis
        self.result_ttl_s = result_ttl_s
        self.active_ttl_s = active_ttl_s
        self.max_stored_bytes_per_key = max_stored_bytes_per_key
        self._create = redis.register_script(_CREATE)
        self._start = redis.register_script(_START)
        self._progress = redis.register_script(_PROGRESS)
        self._finish = redis.register_script(_FINISH)
        self._requeue = redis.register_script(_REQUEUE)
        self._delete = redis.register_script(_DELETE)

    async def create(self, owner: str, spec: JobSpec, job_id: str, active_limit: int = -1) -> tuple[int, JobRecord]:
        """(1 created | 0 existed | -1 over the active limit, the record) for one spec."""
        now = time.time()
        record = JobRecord(
            id=job_id, owner=owner, status=JobStatus.queued.value, progress="0", format=spec.format,
            idempotency_key=spec.idempotency_key or "", request=spec.model_dump_json(), request_hash=request_hash(spec),
            created_at=repr(now), started_at="", finished_at="", expires_at="", attempts="0", worker="",
            error="", report="",
        )
        flat: list[str] = []
        for k in FIELDS:
            flat += [k, record[k]]
        owner_ttl = self.result_ttl_s + 7 * 86_400
        done = await self._create(
            keys=[keys.job(job_id), keys.owner_jobs(owner), keys.active_jobs(owner)],
            args=[active_limit, repr(now), owner_ttl, self.active_ttl_s or 0, *flat],
        )
        if int(done) == 1:
            return 1, record
        if int(done) == -1:
            return -1, record
        existing = await self.get(job_id)
        return 0, existing if existing is not None else record

    async def get(self, job_id: str) -> JobRecord | None:
        # redis-py types a command for its sync and asyncio clients at once (Awaitable[T] | T)
        raw = await self.redis.hgetall(keys.job(job_id))  # type: ignore[misc]
        if not raw:
            return None
        return JobRecord({_s(k): _s(v) for k, v in raw.items()})

    async def start(self, job_id: str, worker: str, attempt: int) -> JobStatus | None:
        s = await self._start(keys=[keys.job(job_id)], args=[repr(time.time()), worker, attempt,
                                                             self.active_ttl_s or 0])
        return JobStatus(_s(s)) if s else None

    async def progress(self, job_id: str, worker: str, pct: float) -> str:
        """The job's status ('gone' once deleted); moves its progress if `worker` runs it."""
        return _s(await self._progress(keys=[keys.job(job_id)], args=[f"{pct:.2f}", worker]))

    async def requeue(self, job_id: str, worker: str) -> bool:
        return bool(int(await self._requeue(keys=[keys.job(job_id)], args=[worker])))

    async def finish(
        self, job_id: str, status: JobStatus, *, owner: str, error: ErrorBody | None = None,
        report: JobReport | None = None, results: dict[str, bytes] | None = None, worker: str = "",
        compressed: bool = False,
    ) -> JobStatus | None:
        """Move an active job to a final state (first writer wins); store its results with the TTL.

        `results` are compressed here, or already (`compressed`, by `compress`). Raises
        ResultQuotaExceeded (nothing changed) when they would pass the owner's stored total."""
        results = results or {}
        fmts = sorted(results)
        progress = "100" if status is JobStatus.complete else ""
        limit = self.max_stored_bytes_per_key if self.max_stored_bytes_per_key is not None else -1
        s = await self._finish(
            keys=[keys.job(job_id), keys.active_jobs(owner), keys.stored_results(owner),
                  keys.stored_result_sizes(owner), *[keys.result(job_id, f) for f in fmts]],
            args=[status.value, repr(time.time()), self.result_ttl_s,
                  error.model_dump_json() if error else "", report.model_dump_json() if report else "",
                  progress, worker, limit, *[results[f] if compressed else compress(results[f]) for f in fmts]],
        )
        if s and _s(s) == "over_quota":
            raise ResultQuotaExceeded(job_id)
        return JobStatus(_s(s)) if s else None

    async def stored_bytes(self, owner: str) -> int:
        """Bytes of the owner's results stored now (those not yet expired)."""
        now = time.time()
        live = {_s(k) for k in await self.redis.zrangebyscore(keys.stored_results(owner), now, "+inf")}
        sizes = await self.redis.hgetall(keys.stored_result_sizes(owner))  # type: ignore[misc]
        return sum(int(v) for k, v in sizes.items() if _s(k) in live)

    async def prune_active(self, owner: str) -> int:
        """Drop ids from the owner's active set whose record is gone (expired unrun); the count left."""
        akey = keys.active_jobs(owner)
        ids = [_s(i) for i in await self.redis.smembers(akey)]  # type: ignore[misc]
        if not ids:
            return 0
        async with self.redis.pipeline(transaction=False) as pipe:
            for i in ids:
                pipe.exists(keys.job(i))
            alive = await pipe.execute()
        gone = [i for i, a in zip(ids, alive, strict=True) if not a]
        if gone:
            await self.redis.srem(akey, *gone)  # type: ignore[misc]
        return len(ids) - len(gone)

    async def delete(self, job_id: str, owner: str) -> JobStatus | None:
        """Delete a job and its results (a running one stops: its worker sees it gone); its old status."""
        s = await self._delete(keys=[keys.job(job_id), keys.active_jobs(owner), keys.owner_jobs(owner),
                                     keys.stored_results(owner), keys.stored_result_sizes(owner),
                                     *[keys.result(job_id, f) for f in JOB_RESULT_FORMATS]])
        return JobStatus(_s(s)) if s else None

    async def result(self, job_id: str, fmt: str) -> bytes | None:
        data = await self.redis.get(keys.result(job_id, fmt))
        return zlib.decompress(data) if data is not None else None

    async def list(
        self, owner: str, offset: int, limit: int, status: JobStatus | None = None
    ) -> tuple[int, list[JobRecord]]:
        """(jobs kept, the page newest first); ids whose record expired are dropped on the way.

        Without `status` only the page is read (ZREVRANGE offset..offset+limit, then more when
        some of those expired): GET /v1/jobs?limit=1 reads one record, not every one of the
        key's. With `status` the key's records are read in pages of LIST_PAGE until the page is
        full, and `total` counts the matches among the records read (every one, when fewer
        than offset + limit match)."""
        zkey = keys.owner_jobs(owner)
        if status is None:
            total = int(await self.redis.zcard(zkey))
            records: _List[JobRecord] = []
            start = offset
            while len(records) < limit:
                page, gone = await self._page(zkey, start, limit - len(records))
                if not page and not gone:
                    break
                total -= len(gone)
                records.extend(page)
                start += len(page)  # the gone ids left the zset: the next ones moved up
            return max(total, len(records)), records
        matches: _List[JobRecord] = []
        start, found = 0, 0
        while True:
            page, gone = await self._page(zkey, start, LIST_PAGE)
            if not page and not gone:
                break
            start += len(page)
            for r in page:
                if r.get("status") == status.value:
                    found += 1
                    if offset < found <= offset + limit:
                        matches.append(r)
            if found >= offset + limit:
                break
        return found, matches

    async def _page(self, zkey: str, start: int, count: int) -> tuple[_List[JobRecord], _List[str]]:
        """(records, ids gone) of ranks start..start+count-1, newest first; gone ids are removed."""
        ids = [_s(i) for i in await self.redis.zrevrange(zkey, start, start + count - 1)]
        if not ids:
            return [], []
        async with self.redis.pipeline(transaction=False) as pipe:
            for i in ids:
                pipe.hgetall(keys.job(i))
            raws = await pipe.execute()
        records, gone = [], []
        for i, raw in zip(ids, raws, strict=True):
            if not raw:
                gone.append(i)
                continue
            records.append(JobRecord({_s(k): _s(v) for k, v in raw.items()}))
        if gone:
            await self.redis.zrem(zkey, *gone)
        return records, gone
