"""Configuration of API keys, rate and concurrency limits, size limits and CORS (prefix STORYMOTION_).

Every limit here is answered with a clear 4xx naming the field (see gateway.security.limits):

| setting                        | default   | answer                                   |
| ------------------------------ | --------- | ---------------------------------------- |
| max_request_bytes              | 1 MiB     | 413 request_too_large (HTTP body, WS message) |
| first_message_timeout_s        | 10 s      | 408 request_timeout (WS /v1/stream)      |
| max_story_chars (GatewaySettings) | 20,000 | 413 story_too_long (field story)         |
| max_scene_locations            | 256       | 413 scene_too_large (scene.locations)    |
| max_scene_obstacles            | 512       | 413 scene_too_large (scene.obstacles)    |
| max_scene_vertices             | 8,192     | 413 scene_too_large (scene.obstacles)    |
| max_motion_s                   | 600 s     | 422 motion_too_long (field story)        |
| max_batch_jobs                 | 500       | 413 batch_too_large (field batch)        |
| rate_per_s / rate_burst        | 20/s, 60  | 429 rate_limited + Retry-After (a batch: one per story) |
| max_streams_per_key            | 8         | 429 too_many_streams + Retry-After (generations, WS, job events) |
| stream_frames_per_s_per_key (GatewaySettings) | 6,000 | a key's streams are paced, not refused |
| max_output_joint_frames (GatewaySettings) | max_motion_s x 30 fps x joints | 413 output_too_large (bodies only) |
| max_active_jobs_per_key        | 2,000     | 429 too_many_jobs + Retry-After          |
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import NoDecode

from runtime.server_limits import ServerLimits
from runtime.settings import StoryMotionSettings


class SecuritySettings(StoryMotionSettings):

    # API keys, comma- or newline-separated: `sha256:<64 hex>` (what to store) or a raw key
    # (hashed when read, never kept), each optionally `name=` first. Or a file of the same,
    # one per line, `#` comments. No keys: the gateway runs open, and only on loopback.
    api_keys: str | None = None
    api_keys_file: Path | None = None
    # Token bucket per key: requests per second refilled, and the bucket size (burst).
    rate_per_s: float = Field(20.0, gt=0)
    rate_burst: int = Field(60, ge=1)
    # Streaming generations (POST /v1/generate, WS /v1/stream) open at once per key.
    max_streams_per_key: int = Field(8, ge=1)
    # Seconds a stream's concurrency lease lives if its gateway dies without releasing it.
    stream_lease_s: int = Field(900, ge=10)
    # Jobs per key that are queued or running at once.
    max_active_jobs_per_key: int = Field(2000, ge=1)
    # Sizes.
    max_request_bytes: int = Field(ServerLimits.max_request_bytes, ge=1024)
    max_scene_locations: int = Field(256, ge=1)
    max_scene_obstacles: int = Field(512, ge=0)
    max_scene_vertices: int = Field(8192, ge=3)
    max_motion_s: float = Field(600.0, gt=0)
    max_batch_jobs: int = Field(500, ge=1)
    # Seconds a WebSocket (/v1/stream) may take to send its request after it opened (408 after:
    # an idle socket holds one of its key's stream slots). Its message is held to max_request_bytes.
    first_message_timeout_s: float = Field(10.0, gt=0)
    # Origins allowed by CORS (comma-separated, exact, e.g. https://studio.example); none: no CORS.
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, value: object) -> object:
        if isinstance(value, str):
            return [o.strip() for o in value.split(",") if o.strip()]
        return value
