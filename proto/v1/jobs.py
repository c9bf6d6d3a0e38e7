"""Batch job wire messages: submit stories, poll their state, fetch results (gateway /v1/jobs).

A job is one generation (proto.v1.gateway.GenerateRequest) run by a worker; its result is the
same as a direct generation's (format 'json': a GenerateResult; 'bvh' / 'glb': the file, with the
reports in JobPublic.report). Times are Unix seconds (UTC); progress is in percent (0-100) of
the output frames made. Stable contract (v1): fields may be added with defaults, never renamed.
"""

from __future__ import annotations

from enum import Enum
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag

from motioncore import CANONICAL_FPS
from proto.v1.common import ErrorBody
from proto.v1.gateway import GenerateRequest, JobResultFormat, Metrics, SegmentTiming, SourceClip

# The most jobs one POST /v1/jobs may carry in the schema; the configured limit
# (STORYMOTION_MAX_BATCH_JOBS, default 500) is checked by the gateway and may be lower.
MAX_BATCH_SCHEMA = 1000
IdempotencyKey = str


class JobStatus(str, Enum):  # noqa: UP042 - a str Enum, as arq's JobStatus
    """Where a job is. queued -> running -> complete | failed; cancelled from queued or running."""

    queued = "queued"
    running = "running"
    complete = "complete"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def terminal(self) -> bool:
        return self in (JobStatus.complete, JobStatus.failed, JobStatus.cancelled)


class JobSpec(GenerateRequest):
    """One story to generate as a job: a GenerateRequest whose result is stored, not streamed."""

    # At most one of `scene` and `scene_name` is checked by GenerateRequest's validator (a 422
    # naming them; neither: the open floor), as for POST /v1/generate; not as a schema `oneOf`,
    # whose anonymous variants client generators turn into colliding models
    # (openapi-python-client dropped JobSpec).
    model_config = ConfigDict(extra="forbid")

    seed: int = Field(0, ge=0, le=2**31 - 1, strict=True,
                      description="Random seed of the clip choice; same seed, same output.")
    fps: float = Field(CANONICAL_FPS, ge=1.0, le=240.0, strict=True,
                       description="Output frame rate, frames/second (30 native; others resampled).")
    format: JobResultFormat = Field(
        "json",
        description="Stored result format: 'json' (a GenerateResult), 'bvh' or 'glb' (GET /v1/jobs/{id}/result).",
    )
    idempotency_key: IdempotencyKey | None = Field(
        None, min_length=1, max_length=128, pattern=r"^[A-Za-z0-9._:\-]+$",
        description="Caller-chosen key: submitting the same key again (same API key) returns the same job, "
        "never a second one, for as long as the job is kept. Letters, digits and . _ : -",
    )


class JobCreateOne(BaseModel):
    """Body of POST /v1/jobs for one story."""

    model_config = ConfigDict(extra="forbid")

    request: JobSpec = Field(description="One job.")

    def specs(self) -> list[JobSpec]:
        return [self.request]


class JobCreateBatch(BaseModel):
    """Body of POST /v1/jobs for several stories."""

    model_config = ConfigDict(extra="forbid")

    batch: list[JobSpec] = Field(
        min_length=1, max_length=MAX_BATCH_SCHEMA,
        description="Several jobs, recorded in order (limit: STORYMOTION_MAX_BATCH_JOBS); on an error part-way, "
        "submit again with the same idempotency keys.",
    )

    def specs(self) -> list[JobSpec]:
        return list(self.batch)


def _job_create_kind(body: object) -> str:
    """Which body this is, by its key: errors then name the item (`batch[3].story`), not both forms."""
    if isinstance(body, dict):
        return "JobCreateBatch" if "batch" in body else "JobCreateOne"
    return "JobCreateBatch" if isinstance(body, JobCreateBatch) else "JobCreateOne"


# Body of POST /v1/jobs: {"request": JobSpec} or {"batch": [JobSpec, ...]}.
JobCreate = Annotated[
    Annotated[JobCreateOne, Tag("JobCreateOne")] | Annotated[JobCreateBatch, Tag("JobCreateBatch")],
    Discriminator(_job_create_kind),
]


class JobReport(BaseModel):
    """The reports of a finished generation (the same as a direct generation's 'done' and picks)."""

    nframes: int = Field(ge=0, description="Frames of the result (at `fps`).")
    fps: float = Field(gt=0, description="Frame rate of the result, frames/second.")
    duration_s: float = Field(ge=0, description="Length of the motion, seconds.")
    metrics: Metrics | None = Field(None, description="Quality metrics of the result.")
    sources: list[SourceClip] = Field(default_factory=list, description="Database clips used.")
    attribution: str = Field("", description="Licence and attribution text of the motion data.")
    warnings: list[str] = Field(default_factory=list, description="Warnings of the plan and of the picks.")
    timeline: list[SegmentTiming] = Field(
        default_factory=list, description="Every segment's times as generated (native 30 fps frames)."
    )
    synthesized_share: float = Field(0.0, description="Share of native frames generated by the blender, [0, 1].")


class JobPublic(BaseModel):
    """A job as the API shows it (GET /v1/jobs/{id})."""

    id: str = Field(description="Job id (derived from the idempotency key when one is given).")
    status: JobStatus = Field(description="queued, running, complete, failed or cancelled.")
    progress_pct: float = Field(ge=0, le=100, description="Output frames made so far, percent.")
    format: JobResultFormat = Field(description="Stored result format.")
    idempotency_key: str | None = Field(None, description="The caller's idempotency key, if any.")
    created_at: float = Field(description="When it was accepted, Unix seconds.")
    started_at: float | None = Field(None, description="When the latest attempt started, Unix seconds.")
    finished_at: float | None = Field(None, description="When it reached a final state, Unix seconds.")
    expires_at: float | None = Field(
        None, description="When the job and its result are deleted, Unix seconds (set once final; "
        "STORYMOTION_RESULT_TTL_S after finishing)."
    )
    attempts: int = Field(ge=0, description="Attempts started (more than 1 after a worker died mid-job).")
    error: ErrorBody | None = Field(None, description="Why it failed (status 'failed').")
    report: JobReport | None = Field(None, description="Reports of the result (status 'complete').")
    result_url: str | None = Field(None, description="Where the result is (status 'complete').")


class JobCreated(BaseModel):
    """Answer of POST /v1/jobs: the jobs in submission order."""

    jobs: list[JobPublic] = Field(description="One per submitted spec, in order.")
    created: list[bool] = Field(
        description="Per job: true if new, false if its idempotency key matched an existing job."
    )


class JobList(BaseModel):
    """GET /v1/jobs: the caller's jobs, newest first."""

    jobs: list[JobPublic] = Field(description="Jobs of this API key, newest first.")
    total: int = Field(ge=0, description="Jobs of this API key still kept.")
    offset: int = Field(ge=0, description="Index of the first job returned.")


class JobEvent(BaseModel):
    """One SSE event of GET /v1/jobs/{id}/events (`event: <status>`, `data: JobEvent JSON`)."""

    id: str = Field(description="Job id.")
    status: JobStatus = Field(description="Current status.")
    progress_pct: float = Field(ge=0, le=100, description="Output frames made so far, percent.")
    error: ErrorBody | None = Field(None, description="Why it failed, if it did.")


__all__ = [
    "MAX_BATCH_SCHEMA",
    "JobCreate",
    "JobCreateBatch",
    "JobCreateOne",
    "JobCreated",
    "JobEvent",
    "JobList",
    "JobPublic",
    "JobReport",
    "JobSpec",
    "JobStatus",
]
