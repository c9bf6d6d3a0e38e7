"""Per-key rate limits (token bucket) and concurrency limits (leases) in Redis.

Both are Lua scripts using Redis's clock (TIME), so every gateway replica shares one view and
clock skew between replicas does not matter. Key names: gateway.jobs.keys.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass

from redis.asyncio import Redis

from gateway.jobs import keys

# KEYS: bucket. ARGV: rate (tokens/s), burst, cost, need. -> {allowed 0|1, retry_after_ms}
# Allowed when the bucket holds min(cost, need) tokens; then cost is taken. need = cost for a
# request; for a batch of stories (each charged as a request) it is what a full bucket holds
# after the batch's own request, so a batch larger than the burst is allowed once the bucket
# is full and leaves it in debt: the key then waits cost / rate seconds in all.
_BUCKET = """
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
local rate, burst, cost, need = tonumber(ARGV[1]), tonumber(ARGV[2]), tonumber(ARGV[3]), tonumber(ARGV[4])
local b = redis.call('HMGET', KEYS[1], 't', 'ts')
local tokens = tonumber(b[1]) or burst
local ts = tonumber(b[2]) or now
tokens = math.min(burst, tokens + math.max(0, now - ts) * rate / 1000)
need = math.min(cost, need)
local allowed, wait = 0, 0
if tokens >= need then
  tokens = tokens - cost
  allowed = 1
else
  wait = math.ceil((need - tokens) * 1000 / rate)
end
redis.call('HSET', KEYS[1], 't', tostring(tokens), 'ts', tostring(now))
redis.call('PEXPIRE', KEYS[1], math.ceil((burst - math.min(tokens, 0)) * 1000 / rate) + 1000)
return {allowed, wait}
"""

# KEYS: lease zset. ARGV: limit, lease id, lease ms. -> {acquired 0|1, ms until the oldest lease ends}
_ACQUIRE = """
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now)
if redis.call('ZCARD', KEYS[1]) < tonumber(ARGV[1]) then
  redis.call('ZADD', KEYS[1], now + tonumber(ARGV[3]), ARGV[2])
  redis.call('PEXPIRE', KEYS[1], tonumber(ARGV[3]))
  return {1, 0}
end
return {0, 0}
"""


@dataclass(frozen=True)
class Decision:
    allowed: bool
    retry_after_s: int  # whole seconds, >= 1 when refused


class RateLimiter:
    def __init__(self, redis: Redis, rate_per_s: float, burst: int, max_streams: int, lease_s: int) -> None:
        self.redis = redis
        self.rate_per_s = rate_per_s
        self.burst = burst
        self.max_streams = max_streams
        self.lease_ms = lease_s * 1000
        self._bucket = redis.register_script(_BUCKET)
        self._acquire = redis.register_script(_ACQUIRE)

    async def hit(self, key_id: str, cost: float = 1.0, need: float | None = None) -> Decision:
        """Take `cost` tokens if the bucket holds min(cost, need) (need: default the cost)."""
        need = cost if need is None else need
        allowed, wait_ms = await self._bucket(keys=[keys.rate(key_id)],
                                              args=[self.rate_per_s, self.burst, cost, need])
        return Decision(bool(int(allowed)), max(1, math.ceil(int(wait_ms) / 1000)) if not int(allowed) else 0)

    async def acquire_stream(self, key_id: str) -> str | None:
        """A lease id if the key has a free stream slot, else None (release it when done)."""
        lease = uuid.uuid4().hex
        ok, _ = await self._acquire(keys=[keys.streams(key_id)], args=[self.max_streams, lease, self.lease_ms])
        return lease if int(ok) else None

    async def release_stream(self, key_id: str, lease: str) -> None:
        await self.redis.zrem(keys.streams(key_id), lease)
