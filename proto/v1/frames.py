"""The compact binary form of a run of frames.

Layout (little-endian):
    4 bytes  magic b"SMF1"
    4 bytes  uint32 header length H
    H bytes  UTF-8 JSON header: {"start_frame", "nframes", "njoints", "fps", "segment_ids"}
    nframes * (3 + 4 * njoints) float32: per frame the root (hip) world position in metres
             (x, y, z; Y up) followed by every joint's local rotation quaternion (w, x, y, z).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass

import numpy as np

MAGIC = b"SMF1"


@dataclass(frozen=True)
class FrameChunk:
    start_frame: int  # index of the first frame in the whole animation
    fps: float  # frames per second
    root_positions: np.ndarray  # (T, 3) float32, metres, world
    rotations: np.ndarray  # (T, J, 4) float32, local quaternions (w, x, y, z)
    segment_ids: np.ndarray  # (T,) int32, index of the plan segment each frame belongs to

    @property
    def nframes(self) -> int:
        return int(self.root_positions.shape[0])


def encode_frame_chunk(chunk: FrameChunk) -> bytes:
    nframes = chunk.nframes
    if chunk.rotations.ndim != 3 or chunk.rotations.shape[0] != nframes or chunk.rotations.shape[2] != 4:
        raise ValueError(f"rotations must be (T, J, 4) with T={nframes}, got {chunk.rotations.shape}")
    if chunk.root_positions.shape != (nframes, 3):
        raise ValueError(f"root_positions must be (T, 3), got {chunk.root_positions.shape}")
    njoints = int(chunk.rotations.shape[1])
    header = json.dumps(
        {
            "start_frame": int(chunk.start_frame),
            "nframes": nframes,
            "njoints": njoints,
            "fps": float(chunk.fps),
            "segment_ids": [int(s) for s in chunk.segment_ids],
        }
    ).encode()
    body = np.concatenate(
        [chunk.root_positions.reshape(nframes, 3), chunk.rotations.reshape(nframes, njoints * 4)], axis=1
    ).astype("<f4")
    return MAGIC + struct.pack("<I", len(header)) + header + body.tobytes()


def decode_frame_chunk(data: bytes) -> FrameChunk:
    if len(data) < 8 or data[:4] != MAGIC:
        raise ValueError("not a StoryMotion frame chunk (bad magic)")
    (header_len,) = struct.unpack("<I", data[4:8])
    try:
        header = json.loads(data[8 : 8 + header_len])
    except ValueError as exc:
        raise ValueError(f"frame chunk header is not JSON: {exc}") from exc
    nframes, njoints = int(header["nframes"]), int(header["njoints"])
    width = 3 + 4 * njoints
    body = np.frombuffer(data, dtype="<f4", offset=8 + header_len)
    if body.size != nframes * width:
        raise ValueError(f"frame chunk body holds {body.size} floats, expected {nframes * width}")
    body = body.reshape(nframes, width)
    return FrameChunk(
        start_frame=int(header["start_frame"]),
        fps=float(header["fps"]),
        root_positions=body[:, :3].copy(),
        rotations=body[:, 3:].reshape(nframes, njoints, 4).copy(),
        segment_ids=np.asarray(header["segment_ids"], dtype=np.int32),
    )
