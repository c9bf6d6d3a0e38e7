"""Blender wire messages: a sequence of clips to join, and how to join them.

Clips come either as references into the motion database (`BlendRequest`, JSON) or as raw
frames (`POST /v1/blend/frames`: the body is one or more binary frame chunks, proto.v1.frames,
back to back, one per clip; each chunk's first segment id is that clip's segment index).
The answer is always binary frame chunks (proto.v1.frames) back to back, in frame order, one
run of frames per clip; the total frame count equals the sum of the clips' frame counts
(a transition replaces frames around a junction, it adds none). 30 fps throughout.
"""

from __future__ import annotations

import struct
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from proto.v1.common import ClipRef
from proto.v1.frames import MAGIC, FrameChunk, decode_frame_chunk

BlendMethod = Literal["zero_velocity", "interpolation", "inertialization", "pmt", "pmt_no_pg", "pmt_no_pg_no_dam"]
FRAMES_MEDIA_TYPE = "application/x-storymotion-frames"


class BlendSegment(BaseModel):
    """One clip of the sequence, already placed on the ground by retrieval (ClipRef's 2D transform)."""

    model_config = ConfigDict(extra="forbid")

    clip: ClipRef = Field(description="Frames [start, stop) of a database clip, with their ground alignment.")
    segment_index: int = Field(ge=0, description="Index of the plan segment these frames belong to.")


class BlendRequest(BaseModel):
    """Join consecutive clips with generated transitions."""

    model_config = ConfigDict(extra="forbid")

    segments: list[BlendSegment] = Field(min_length=1, description="Clips in playing order (at least one).")
    method: BlendMethod = Field("pmt", description="Transition generator; the trained model by default.")
    transition_frames: int = Field(
        10, description="Frames of each transition (30 fps), 1 .. the service's maximum (70)."
    )


class BlendInfo(BaseModel):
    """What a blender service can do (GET /v1/blend/info)."""

    db_version: str = Field(description="Content hash of the motion database the service reads.")
    methods: list[str] = Field(description="Methods this instance can run (model methods need their checkpoint).")
    default_method: str = Field(description="Method used when a request names none.")
    max_transition_frames: int = Field(description="Longest accepted transition, frames (30 fps).")
    njoints: int = Field(description="Joint count J of the skeleton frames are expressed on.")
    fps: float = Field(description="Frame rate, frames per second.")
    checkpoint: dict = Field(
        default_factory=dict, description="Checkpoint details: file, size_bytes, db_version, parameters."
    )


def split_frame_chunks(data: bytes) -> list[FrameChunk]:
    """Decode binary frame chunks written back to back (as the blender's answers are)."""
    chunks, pos = [], 0
    while pos < len(data):
        if data[pos : pos + 4] != MAGIC or len(data) < pos + 8:
            raise ValueError(f"byte {pos}: not a StoryMotion frame chunk (bad magic)")
        (header_len,) = struct.unpack("<I", data[pos + 4 : pos + 8])
        import json

        try:
            header = json.loads(data[pos + 8 : pos + 8 + header_len])
            size = 8 + header_len + 4 * int(header["nframes"]) * (3 + 4 * int(header["njoints"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"byte {pos}: frame chunk header is not valid: {exc}") from exc
        if pos + size > len(data):
            raise ValueError(f"byte {pos}: frame chunk is truncated")
        chunks.append(decode_frame_chunk(data[pos : pos + size]))
        pos += size
    return chunks
