"""Scheduler settings (environment variables with the STORYMOTION_ prefix)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, SecretStr

from motioncore import CANONICAL_FPS
from runtime.settings import StoryMotionSettings


class SchedulerSettings(StoryMotionSettings):

    llm_url: str | None = Field(
        default=None,
        description="Base URL of an OpenAI-compatible API, e.g. http://localhost:8000/v1 "
        "(the client POSTs {llm_url}/chat/completions). Unset: backend 'llm' falls back to rules.",
    )
    llm_model: str = Field(default="gpt-4o-mini", description="Model name sent to the LLM endpoint.")
    llm_api_key: SecretStr | None = Field(default=None, description="Bearer token for the LLM endpoint.")
    llm_timeout_s: float = Field(default=20.0, gt=0, description="Timeout of one LLM request, seconds.")
    llm_dialect: Literal["auto", "openai", "llama.cpp", "ollama"] = Field(
        default="auto", description="Structured-output form the LLM server speaks: openai (response_format "
        "json_schema), llama.cpp (json_object + schema), ollama (/api/chat format); auto tries them in that order "
        "and keeps the first the server does not refuse.")
    llm_max_tokens: int = Field(default=1024, gt=0, description="Most tokens of one LLM answer.")
    llm_context_tokens: int | None = Field(
        default=None, gt=0, description="The LLM server's context size, tokens (prompt + answer). Unset: asked of "
        "the server (llama.cpp's /props), else 4096 (what `make llm`'s server runs with).")
    scheduler_max_story_chars: int = Field(
        default=20_000, gt=0, description="Longest accepted story, characters (about 3,500 words)."
    )
    scheduler_max_step_s: float = Field(
        default=600.0, gt=0, description="Longest duration one step may state, seconds."
    )
    scheduler_max_plan_s: float = Field(default=3600.0, gt=0, description="Longest plan, seconds.")
    scheduler_max_segments: int = Field(default=2000, gt=0, description="Most segments in one plan.")
    scheduler_clearance_m: float = Field(
        default=0.3, ge=0, description="Distance every path sample keeps from obstacles, metres."
    )
    scheduler_fps: float = Field(default=CANONICAL_FPS, gt=0, description="Plan sample rate, frames per second.")
    scheduler_open_vocabulary_floor: float = Field(
        default=0.5, ge=-1, le=1,
        description="Least sentence-encoder similarity between a clause whose verb no rule knows and its nearest "
        "motion caption for it to become an action (below: left out, with a warning naming the nearest).",
    )
    scheduler_host: str = Field(default="127.0.0.1", description="Bind address of the HTTP service.")
    scheduler_port: int = Field(default=8001, description="Port of the HTTP service.")
