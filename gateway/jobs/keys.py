"""Every Redis key name the jobs and the security layer use, in one place (arq's own included).

Ours live under `storymotion:v1:`; arq's queue name is re-exported from arq.constants so that
nothing else spells it (arq names its other keys itself). Key ids (`owner`) are the
first 16 hex digits of an API key's sha256, never the key itself.

    storymotion:v1:job:{id}              hash   the job record (fields: gateway.jobs.store.FIELDS);
                                                no TTL while active, STORYMOTION_RESULT_TTL_S once final
    storymotion:v1:result:{id}:{fmt}     string the result, zlib-compressed (fmt: proto.v1.gateway.JOB_RESULT_FORMATS,
                                                'json' | 'bvh' | 'glb' and any registered job format); same TTL
    storymotion:v1:owner:{owner}         zset   job id -> created (Unix s); the per-key listing
    storymotion:v1:active:{owner}        set    job ids not yet final (the per-key active-job limit)
    storymotion:v1:rate:{owner}          hash   token bucket {t: tokens, ts: ms} of the rate limit
    storymotion:v1:streams:{owner}       zset   lease id -> expiry (ms) of open streaming generations
    storymotion:v1:worker:{worker id}    string heartbeat of a live worker (TTL 15 s; readiness, `--scale`)
"""

from __future__ import annotations

from arq.constants import default_queue_name

PREFIX = "storymotion:v1:"

# arq's queue: a zset job id -> score = enqueue/defer time in ms.
ARQ_QUEUE = default_queue_name


def job(job_id: str) -> str:
    return f"{PREFIX}job:{job_id}"


def result(job_id: str, fmt: str) -> str:
    return f"{PREFIX}result:{job_id}:{fmt}"


def owner_jobs(owner: str) -> str:
    return f"{PREFIX}owner:{owner}"


def active_jobs(owner: str) -> str:
    return f"{PREFIX}active:{owner}"


def stored_results(owner: str) -> str:
    """zset: the result keys of an owner's complete jobs, scored by when they expire (Unix s)."""
    return f"{PREFIX}stored:{owner}"


def stored_result_sizes(owner: str) -> str:
    """hash: result key -> its bytes, for the owner's total (JobsSettings.max_stored_bytes_per_key)."""
    return f"{PREFIX}stored_bytes:{owner}"


def rate(owner: str) -> str:
    return f"{PREFIX}rate:{owner}"


def streams(owner: str) -> str:
    return f"{PREFIX}streams:{owner}"


# Heartbeat of a live worker (string, TTL WORKER_TTL_S): `storymotion:v1:worker:{worker id}`.
WORKER_TTL_S = 15
WORKER_PATTERN = f"{PREFIX}worker:*"


def worker(worker_id: str) -> str:
    return f"{PREFIX}worker:{worker_id}"
