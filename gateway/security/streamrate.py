"""Frames per second of wall time one API key's streams may send.

A stream (NDJSON, SSE, binary records, the WebSocket) is for motion of any length, so it has
no per-request total; what bounds it is this per-key budget: a token bucket of frames refilled
at GatewaySettings.stream_frames_per_s_per_key, holding `burst_s` seconds of them. Each chunk
of frames a stream sends is charged after it left; a key in debt waits (its streams are paced,
not cut) until the bucket has refilled. Per gateway process, as the key's output budget is
(gateway.security.budget); the number of streams per key is the Redis limiter's.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Awaitable, Callable

import anyio


class StreamRate:
    def __init__(self, frames_per_s: float, burst_s: float = 2.0) -> None:
        self.frames_per_s = float(frames_per_s)
        self.burst = self.frames_per_s * burst_s
        self._buckets: dict[str, tuple[float, float]] = {}  # key -> (tokens, monotonic time)
        self._lock = threading.Lock()

    def charge(self, key: str, nframes: int) -> float:
        """Take `nframes` from the key's bucket; the seconds its streams should wait now (0 if none)."""
        now = time.monotonic()
        with self._lock:
            tokens, at = self._buckets.get(key, (self.burst, now))
            tokens = min(self.burst, tokens + (now - at) * self.frames_per_s) - nframes
            if tokens >= self.burst:
                self._buckets.pop(key, None)  # full: forget the key
            else:
                self._buckets[key] = (tokens, now)
        return max(0.0, -tokens / self.frames_per_s)

    def pacer(self, key: str) -> Callable[[int], Awaitable[None]]:
        """An async callable charging `key` for frames sent and sleeping while it is in debt."""

        async def pace(nframes: int) -> None:
            if nframes > 0:
                wait = self.charge(key, nframes)
                if wait > 0:
                    await anyio.sleep(wait)

        return pace
