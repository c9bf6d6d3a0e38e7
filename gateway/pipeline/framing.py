"""From the blender's 30 fps chunks of any size to exactly `nframes` output frames at `fps`.

When the frame count of a result is fixed before any frame exists (a BVH header states it
first), the assembler trims frames past the end and, should the blender stop short, holds
the last pose; open-ended (nframes None), it emits every frame the source covers and sets
the count at `finish` from the source's length. Other rates are resampled on the fly: output frame k is at
source time k * fps_in / fps_out, positions interpolated linearly, rotations by slerp, using
the last source frame of the previous chunk across chunk borders.
"""

from __future__ import annotations

import math

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.rotations import quat_slerp
from proto.v1.frames import FrameChunk


def frame_count(duration_s: float, fps: float) -> int:
    """Frames of a result of `duration_s` seconds at `fps` (frame k at t = k / fps)."""
    return max(1, int(round(duration_s * fps)))


class FrameAssembler:
    def __init__(self, nframes: int | None, fps_out: float, fps_in: float = CANONICAL_FPS, max_chunk: int = 30) -> None:
        if (nframes is not None and nframes < 1) or fps_out <= 0 or fps_in <= 0 or max_chunk < 1:
            raise ValueError(f"bad assembler arguments {nframes}, {fps_out}, {fps_in}, {max_chunk}")
        self.nframes = nframes
        self.fps_out = float(fps_out)
        self.fps_in = float(fps_in)
        self.max_chunk = max_chunk
        self.emitted = 0  # output frames produced so far
        self._step = self.fps_in / self.fps_out  # source frames per output frame
        self._same_rate = abs(self._step - 1.0) < 1e-9
        # Source frames kept: [base, base + len) of the whole 30 fps stream.
        self._base = 0
        self._root = np.zeros((0, 3), np.float32)
        self._rot: np.ndarray | None = None
        self._seg = np.zeros((0,), np.int32)

    @property
    def done(self) -> bool:
        return self.nframes is not None and self.emitted >= self.nframes

    def push(self, chunk: FrameChunk) -> list[FrameChunk]:
        if self.done:
            return []
        rot = np.asarray(chunk.rotations, np.float32)
        if self._rot is None:
            self._rot = np.zeros((0,) + rot.shape[1:], np.float32)
        self._root = np.concatenate([self._root, np.asarray(chunk.root_positions, np.float32)])
        self._rot = np.concatenate([self._rot, rot])
        self._seg = np.concatenate([self._seg, np.asarray(chunk.segment_ids, np.int32)])
        return self._emit(final=False)

    def finish(self) -> list[FrameChunk]:
        """Everything still owed; holds the last pose if the source ran short."""
        if self._rot is None or len(self._root) == 0:
            if self.done:
                return []
            raise RuntimeError("the blender produced no frames")
        if self.nframes is None:
            self.nframes = frame_count((self._base + len(self._root)) / self.fps_in, self.fps_out)
        return self._emit(final=True)

    def _emit(self, final: bool) -> list[FrameChunk]:
        assert self._rot is not None
        available = self._base + len(self._root)  # one past the last source frame held
        ks = []
        k = self.emitted
        limit = self.nframes if self.nframes is not None else math.inf
        while k < limit:
            s = k * self._step
            i1 = int(math.floor(s + 1e-9)) + (0 if self._same_rate else 1)
            if i1 >= available and not final:
                break
            ks.append(k)
            k += 1
        if not ks:
            return []
        karr = np.asarray(ks)
        src = karr * self._step  # fractional source frame of each output frame
        i0 = np.floor(src + 1e-9).astype(np.int64)
        w = np.clip(src - i0, 0.0, 1.0)
        last = available - 1
        i0c = np.minimum(i0, last) - self._base
        i1c = np.minimum(i0 + 1, last) - self._base
        if self._same_rate:
            root, rot = self._root[i0c], self._rot[i0c]
        else:
            root = (1 - w)[:, None] * self._root[i0c] + w[:, None] * self._root[i1c]
            rot = quat_slerp(
                self._rot[i0c], self._rot[i1c], np.broadcast_to(w[:, None], rot_w_shape(self._rot, len(ks)))
            )
        seg = np.where(w < 0.5, self._seg[i0c], self._seg[i1c])
        out = []
        for a in range(0, len(ks), self.max_chunk):
            b = min(a + self.max_chunk, len(ks))
            out.append(
                FrameChunk(
                    start_frame=int(ks[a]),
                    fps=self.fps_out,
                    root_positions=np.asarray(root[a:b], np.float32),
                    rotations=np.asarray(rot[a:b], np.float32),
                    segment_ids=np.asarray(seg[a:b], np.int32),
                )
            )
        self.emitted = ks[-1] + 1
        # Drop source frames no later output frame needs.
        if not self.done:
            keep_from = int(math.floor(self.emitted * self._step + 1e-9))
            drop = min(max(0, keep_from - self._base), len(self._root) - 1)
            if drop > 0:
                self._root, self._rot, self._seg = self._root[drop:], self._rot[drop:], self._seg[drop:]
                self._base += drop
        return out


def rot_w_shape(rot: np.ndarray, n: int) -> tuple[int, int]:
    return (n, rot.shape[1])
