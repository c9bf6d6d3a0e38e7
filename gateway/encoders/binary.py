"""The binary stream for game servers: length-prefixed records.

Each record is `uint32 little-endian length` + payload. A payload that starts with b"SMF1"
is a frame chunk in the form of proto/v1/frames.py (decode_frame_chunk); any other payload
is the UTF-8 JSON of a stream message (plan, pick, done, error) as in the NDJSON form.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator

from gateway.errors import error_body
from gateway.pipeline.orchestrator import Generation
from proto.v1.frames import FrameChunk, encode_frame_chunk
from proto.v1.gateway import ErrorMessage, PickMessage


def record(payload: bytes) -> bytes:
    return struct.pack("<I", len(payload)) + payload


def read_records(data: bytes) -> list[bytes]:
    """Split a whole binary stream into its payloads (clients and tests)."""
    out, pos = [], 0
    while pos < len(data):
        if pos + 4 > len(data):
            raise ValueError("truncated record length")
        (n,) = struct.unpack("<I", data[pos : pos + 4])
        if pos + 4 + n > len(data):
            raise ValueError("truncated record")
        out.append(data[pos + 4 : pos + 4 + n])
        pos += 4 + n
    return out


def decode_message(payload: bytes) -> dict | FrameChunk:
    from proto.v1.frames import MAGIC, decode_frame_chunk

    return decode_frame_chunk(payload) if payload[:4] == MAGIC else json.loads(payload)


def encode_binary(generation: Generation) -> Iterator[bytes]:
    yield record(generation.plan_message().model_dump_json().encode())
    try:
        for kind, payload in generation.events():
            if kind == "frames":
                yield record(encode_frame_chunk(payload))  # type: ignore[arg-type]
            elif kind == "pick":
                yield record(PickMessage(pick=payload).model_dump_json().encode())  # type: ignore[arg-type]
            else:
                yield record(payload.model_dump_json().encode())  # type: ignore[attr-defined]
    except Exception as exc:  # noqa: BLE001 - in band, like NDJSON
        _, body, _ = error_body(exc)
        yield record(ErrorMessage(error=body).model_dump_json().encode())
