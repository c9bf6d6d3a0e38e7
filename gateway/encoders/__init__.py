"""Output formats of a generation. Each encoder turns a `Generation` into a byte stream.

Errors that happen after the response has started cannot change the HTTP status: the
NDJSON, SSE, WebSocket and binary forms end with an in-band "error" message instead (same
body as the HTTP error envelope); a BVH ends short of its declared frame count; a GLB is empty.
Which encoder serves which format is the format registry's (gateway/formats.py); ENCODERS is
its view by name.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Generation


class _Encoders(Mapping[str, "Callable[[Generation], Iterator[bytes]]"]):
    """format name -> encoder, read from the registry on every lookup (formats registered
    later are there too). The registry is imported on first use: it imports the encoders."""

    def _registry(self) -> dict:
        from gateway.formats import formats

        return {f.name: f.encoder for f in formats()}

    def __getitem__(self, name: str) -> Callable[[Generation], Iterator[bytes]]:
        return self._registry()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._registry())

    def __len__(self) -> int:
        return len(self._registry())


ENCODERS: Mapping[str, Callable[[Generation], Iterator[bytes]]] = _Encoders()

__all__ = ["ENCODERS"]
