"""Blender wire messages: a sequence of clips to join, and how to join them.

Clips come either as references into the motion database (`BlendRequest`, JSON) or as raw
frames (`POST /v1/blend/frames`: the body is one or more binary frame chunks, proto.v1.frames,
back to back, one per clip; each chunk's first segment id is that clip's segment index).
The answer is always binary frame chunks (proto.v1.frames) back to back, in frame order, one
run of frames per clip; the total frame count equals the sum of the clips' frame counts
(a transition replaces frames around a junction, it adds none). 30 fps throughout.

WS /v1/blend/stream streams both ways (a POST cannot: the client sends its whole body before
it reads), so clips can go in as retrieval picks them and frames come out at once:
    client -> BlendStreamStart (text, first)
    client -> BlendStreamSegment (text, one per clip), then BlendStreamEnd (text, last)
    server -> proto.v1.frames chunks (binary), as soon as each part of the blend is final
    server -> BlendStreamDone then close, or BlendStreamError then close
A text message that does not parse is answered with a BlendStreamError naming its field;
a client that goes away ends the segment stream, so the blender stops at once.
"""

from __future__ import annotations

import struct
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from proto.v1.common import ClipRef, LayerClip
from proto.v1.errors import InBandError, StageError, field_path
from proto.v1.frames import MAGIC, FrameChunk, decode_frame_chunk

BlendMethod = Literal["zero_velocity", "interpolation", "inertialization", "pmt", "pmt_no_pg", "pmt_no_pg_no_dam"]
FRAMES_MEDIA_TYPE = "application/x-storymotion-frames"


class BlendSegment(BaseModel):
    """One clip of the sequence, already placed on the ground by retrieval (ClipRef's 2D transform)."""

    model_config = ConfigDict(extra="forbid")

    clip: ClipRef = Field(description="Frames [start, stop) of a database clip, with their ground alignment.")
    segment_index: int = Field(ge=0, description="Index of the plan segment these frames belong to.")
    layer: LayerClip | None = Field(
        default=None, description="Upper-body layer (retrieval's Pick.layer): spine and above from this "
        "looped action clip, blended per joint; null = the whole body from `clip`.")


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


class BlendStreamStart(BaseModel):
    """Client -> server, the first text message of WS /v1/blend/stream: how to join the clips."""

    model_config = ConfigDict(extra="forbid")

    # Optional so that first messages written before the protocol was declared still parse.
    type: Literal["start"] = Field(default="start", description="Message kind; may be left out of this first message.")
    method: BlendMethod = Field("pmt", description="Transition generator; the trained model by default.")
    transition_frames: int = Field(
        10, description="Frames of each transition (30 fps), 1 .. the service's maximum (70)."
    )


class BlendStreamSegment(BaseModel):
    """Client -> server: the next clip of the sequence, in playing order."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["segment"] = Field(default="segment", description="Message kind.")
    segment: BlendSegment = Field(description="The clip; the n-th of these is segments[n] in error fields.")


class BlendStreamEnd(BaseModel):
    """Client -> server: no more clips; the server finishes the blend and answers done."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["end"] = Field(default="end", description="Message kind.")


class BlendStreamDone(BaseModel):
    """Server -> client: every frame has been sent; the server closes the socket next."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["done"] = Field(default="done", description="Message kind.")


class BlendStreamError(InBandError):
    """Server -> client: the blend stopped; the server closes the socket next. `status` is what
    POST /v1/blend would answer for the same error (proto.v1.errors.InBandError); the gateway
    maps it as it maps an HTTP answer."""

    type: Literal["error"] = Field(default="error", description="Message kind.")


# The text messages after the first, told apart by `type`.
BlendStreamClientMessage = Annotated[BlendStreamSegment | BlendStreamEnd, Field(discriminator="type")]
BlendStreamServerMessage = Annotated[BlendStreamDone | BlendStreamError, Field(discriminator="type")]
_CLIENT_MESSAGE: TypeAdapter[BlendStreamSegment | BlendStreamEnd] = TypeAdapter(BlendStreamClientMessage)
_SERVER_MESSAGE: TypeAdapter[BlendStreamDone | BlendStreamError] = TypeAdapter(BlendStreamServerMessage)


class BlendStreamMessageError(StageError, ValueError):
    """A stream text message that does not parse (422); `field` is the offending field's path."""


def _message_error(exc: ValidationError, tagged: bool, segment_index: int | None = None) -> BlendStreamMessageError:
    first = exc.errors()[0]
    loc: list[str | int] = list(first.get("loc", ()))
    if first["type"] in ("union_tag_invalid", "union_tag_not_found"):
        loc = ["type"]  # pydantic reports a bad discriminator at the message's root
    elif tagged:
        loc = loc[1:]  # a union's errors start with the tag that chose the model: not a field
    if len(loc) > 1 and loc[0] == "segment" and segment_index is not None:
        # Name the clip by its place in the sequence, as the blender's own errors do.
        loc = ["segments", segment_index, *loc[1:]]
    field = field_path(loc)
    return BlendStreamMessageError(f"{field or 'message'}: {first.get('msg')}", field)


def parse_blend_stream_start(text: str | bytes) -> BlendStreamStart:
    """The first client message; raises BlendStreamMessageError naming the bad field."""
    try:
        return BlendStreamStart.model_validate_json(text)
    except ValidationError as exc:
        raise _message_error(exc, tagged=False) from None


def parse_blend_stream_message(text: str | bytes, segment_index: int) -> BlendStreamSegment | BlendStreamEnd:
    """A client message after the first; `segment_index` is the clip it would be, for error fields."""
    try:
        return _CLIENT_MESSAGE.validate_json(text)
    except ValidationError as exc:
        raise _message_error(exc, tagged=True, segment_index=segment_index) from None


def parse_blend_stream_reply(text: str | bytes) -> BlendStreamDone | BlendStreamError:
    """A server text message; raises BlendStreamMessageError naming the bad field."""
    try:
        return _SERVER_MESSAGE.validate_json(text)
    except ValidationError as exc:
        raise _message_error(exc, tagged=True) from None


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
