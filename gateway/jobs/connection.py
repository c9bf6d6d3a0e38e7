"""One Redis connection pool per process (an arq ArqRedis), made lazily in the running loop.

Commands are retried with backoff on connection errors, so that a Redis restart (AOF on, a
second or two) is ridden through instead of failing: the gateway retries for about a second
and then answers 503 + Retry-After; a worker keeps retrying for about fifteen seconds (and then
reconnects, see gateway.jobs.worker).
"""

from __future__ import annotations

import asyncio
from urllib.parse import urlparse

from arq.connections import ArqRedis, RedisSettings
from redis.asyncio.retry import Retry
from redis.backoff import ExponentialBackoff
from redis.exceptions import ConnectionError as RedisConnectionError
from redis.exceptions import TimeoutError as RedisTimeoutError


def redis_settings(url: str, retries: int) -> RedisSettings:
    """arq RedisSettings from a redis:// URL, with `retries` retried attempts on connection errors."""
    settings = RedisSettings.from_dsn(url)
    settings.conn_timeout = 2
    settings.retry = Retry(ExponentialBackoff(cap=1.0, base=0.05), retries)
    settings.retry_on_error = [RedisConnectionError, RedisTimeoutError, OSError]
    settings.retry_on_timeout = True
    return settings


def make_redis(url: str, retries: int) -> ArqRedis:
    """An ArqRedis client (no round trip yet; connections open on first use)."""
    parsed = urlparse(url)
    if parsed.scheme not in ("redis", "rediss", "unix"):
        raise ValueError(f"STORYMOTION_REDIS_URL must be redis://host:port/db, got {url!r}")
    s = redis_settings(url, retries)
    return ArqRedis(
        host=s.host, port=s.port, db=s.database, username=s.username, password=s.password, ssl=s.ssl,
        socket_connect_timeout=s.conn_timeout, socket_timeout=10, retry=s.retry,
        retry_on_error=s.retry_on_error, retry_on_timeout=True, health_check_interval=30,
    )


class RedisProvider:
    """The app's Redis client, created on first use (in the server's event loop) and closed at shutdown."""

    def __init__(self, url: str | None, retries: int = 4) -> None:
        self.url = url
        self.retries = retries
        self._redis: ArqRedis | None = None
        self._lock = asyncio.Lock()

    @property
    def configured(self) -> bool:
        return self.url is not None

    async def get(self) -> ArqRedis:
        if self.url is None:
            raise RuntimeError("no STORYMOTION_REDIS_URL configured")
        if self._redis is None:
            async with self._lock:
                if self._redis is None:
                    self._redis = make_redis(self.url, self.retries)
        return self._redis

    async def close(self) -> None:
        if self._redis is not None:
            await self._redis.aclose()
            self._redis = None
