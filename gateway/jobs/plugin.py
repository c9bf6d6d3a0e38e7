"""Plugging the jobs into the gateway app: the /v1/jobs routes and one Redis pool per app.

`install_jobs(app, settings)` is called by gateway.app.create_app. The Redis client is made
on first use (in the server's loop) and closed when the app's lifespan ends (create_app's).
"""

from __future__ import annotations

import logging

from fastapi import FastAPI

from gateway.jobs.connection import RedisProvider
from gateway.jobs.service import JobService
from gateway.jobs.settings import JobsSettings
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings

log = logging.getLogger("storymotion.gateway.jobs")


class JobsPlugin:
    def __init__(self, redis: RedisProvider, settings: JobsSettings, security: SecuritySettings) -> None:
        self.redis = redis
        self.settings = settings
        self.limits = Limits.from_settings(security)
        self.max_active = security.max_active_jobs_per_key
        self._service: JobService | None = None

    async def service(self) -> JobService:
        if self._service is None:
            self._service = JobService(await self.redis.get(), self.settings, self.limits, self.max_active)
        return self._service


def install_jobs(app: FastAPI, jobs_settings: JobsSettings | None = None,
                 security_settings: SecuritySettings | None = None) -> RedisProvider:
    """Add the jobs routes; returns the app's RedisProvider (shared with gateway.security)."""
    from gateway.routes import jobs as jobs_routes

    settings = jobs_settings or JobsSettings()
    redis = RedisProvider(settings.redis_url)
    app.state.redis = redis
    app.state.jobs = JobsPlugin(redis, settings, security_settings or SecuritySettings()) if redis.configured else None
    if not redis.configured:
        log.warning("no STORYMOTION_REDIS_URL: /v1/jobs answers 501 (jobs need Redis)")
    app.include_router(jobs_routes.router)
    return redis
