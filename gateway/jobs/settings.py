"""Configuration of the job queue and its workers (environment prefix STORYMOTION_)."""

from __future__ import annotations

from pydantic import Field

from runtime.settings import StoryMotionSettings


class JobsSettings(StoryMotionSettings):

    # Redis shared by every gateway replica and worker (jobs, rate limits). None: no jobs and no
    # rate limits (the embedded demo); the jobs routes then answer 501 jobs_not_configured.
    redis_url: str | None = None
    # Seconds a job may run before arq cancels it. arq re-runs the job of a worker that died
    # (SIGKILL, OOM, power) only when its in-progress key expires, job_timeout_s + 10 s after
    # the job started: this is also the worst-case recovery delay. Sized for the longest job the
    # limits allow (STORYMOTION_MAX_MOTION_S of motion); see the README, "Batch jobs".
    job_timeout_s: int = Field(120, ge=1)
    # Attempts per job (a worker death counts as one); after that the job is 'failed'.
    max_tries: int = Field(3, ge=1)
    # Seconds a finished (complete, failed, cancelled) job and its result are kept.
    result_ttl_s: int = Field(86_400, ge=1)
    # Largest stored result, bytes after zlib compression (413 result_too_large, naming it, once
    # the worker has planned a job expected above it; gateway.jobs.result_size). None: what the
    # largest body allows (GatewaySettings.max_output_joint_frames, from STORYMOTION_MAX_MOTION_S)
    # at 24 bytes per joint-frame, at least 16 MiB: 16 MiB at the default 600 s (whose largest
    # result compresses to about 6.4 MB), 55 MB at 3,600 s.
    max_result_bytes: int | None = Field(None, ge=1024)
    # Seconds a queued job may wait for a worker before it fails as expired (arq's `expires`).
    queue_expiry_s: int = Field(86_400, ge=60)
    # Bytes of stored results (compressed) one API key may hold at once: a job whose result
    # would pass it fails as results_quota_exceeded (its owner deletes older jobs, or waits for
    # them to expire). Sixteen of the largest results.
    max_stored_bytes_per_key: int = Field(256 * 1024 * 1024, ge=1024)

    def active_ttl_s(self) -> int:
        """Seconds a queued or running job record lives at most (a TTL, so that jobs no worker
        takes cannot fill Redis): the queue expiry, every attempt's timeout, and a margin."""
        return self.queue_expiry_s + self.job_timeout_s * (self.max_tries + 1) + 600
    # Jobs one worker process runs at once. The pipeline is CPU-bound: scale with processes.
    worker_max_jobs: int = Field(1, ge=1)
    # Seconds between a worker's looks at the queue, and between its progress writes.
    worker_poll_s: float = Field(0.2, gt=0)
    progress_interval_s: float = Field(0.25, gt=0)
    # Seconds between the SSE progress stream's reads of the job; the stream's lifetime cap.
    events_poll_s: float = Field(0.25, gt=0)
    events_max_s: float = Field(3600.0, gt=0)
    # A file the worker rewrites every 5 s once ready (a container health check reads its mtime).
    worker_health_file: str | None = None
    # "module:callable" returning a gateway Pipeline, for the worker (tests use fake stages);
    # default: gateway.pipeline.factory.build_pipeline with the gateway's settings.
    worker_pipeline_factory: str | None = None
