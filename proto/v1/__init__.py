"""StoryMotion wire protocol, version 1."""

from proto.v1.common import ClipRef, ErrorBody, ErrorEnvelope, LayerClip, SkeletonMessage
from proto.v1.frames import FrameChunk, decode_frame_chunk, encode_frame_chunk

PROTOCOL_VERSION = "v1"

__all__ = [
    "PROTOCOL_VERSION",
    "ClipRef",
    "LayerClip",
    "ErrorBody",
    "ErrorEnvelope",
    "FrameChunk",
    "SkeletonMessage",
    "decode_frame_chunk",
    "encode_frame_chunk",
]
