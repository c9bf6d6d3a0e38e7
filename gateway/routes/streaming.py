"""Driving a synchronous generation from async handlers, and stopping it when the client goes.

The pipeline is CPU-bound synchronous code; each step runs in a worker thread. When the
client disconnects, Starlette cancels the response task: the `finally` below then closes the
encoder and the generation (shielded, in a thread), which closes the blender's and
retrieval's generators — nothing keeps running and nothing is left behind.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from typing import TypeVar

import anyio

from gateway.pipeline.orchestrator import Generation

T = TypeVar("T")
_END = object()


def _next(it: Iterator[T]) -> T | object:
    return next(it, _END)


def _close(it: Iterator, generation: Generation) -> None:
    try:
        close = getattr(it, "close", None)
        if close is not None:
            close()
    finally:
        generation.close()


async def drive(generation: Generation, encoder: Callable[[Generation], Iterator[T]],
                pace: Callable[[int], Awaitable[None]] | None = None) -> AsyncIterator[T]:
    """The encoder's items, each made in a worker thread. `pace` (gateway.security.streamrate)
    is awaited with the frames each item carried, after it left: a key over its frames per
    second waits there."""
    it = encoder(generation)
    sent = 0
    try:
        while True:
            item = await anyio.to_thread.run_sync(_next, it)
            if item is _END:
                return
            yield item  # type: ignore[misc]
            if pace is not None:
                now = generation.frames_sent
                await pace(now - sent)
                sent = now
    finally:
        generation.cancelled.set()  # seen by the worker thread between steps
        with anyio.CancelScope(shield=True):
            await anyio.to_thread.run_sync(_close, it, generation)
