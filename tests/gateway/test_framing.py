"""FrameAssembler: exact frame counts, trimming, padding, on-the-fly resampling across chunks."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.pipeline.framing import FrameAssembler, frame_count
from motioncore.resample import resample_motion
from motioncore.rotations import quat_normalize
from motioncore.skeleton import Motion
from proto.v1.frames import FrameChunk
from tests.gateway.fakes import SKELETON


def random_motion(nframes: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    root = np.cumsum(rng.normal(0, 0.02, (nframes, 3)), axis=0)
    rot = quat_normalize(np.array([1, 0, 0, 0]) + np.cumsum(rng.normal(0, 0.02, (nframes, 5, 4)), axis=0))
    return root, rot


def chunks_of(root: np.ndarray, rot: np.ndarray, sizes: list[int]) -> list[FrameChunk]:
    out, start = [], 0
    for n in sizes:
        out.append(
            FrameChunk(
                start,
                30.0,
                root[start : start + n].astype(np.float32),
                rot[start : start + n].astype(np.float32),
                np.full(n, len(out), np.int32),
            )
        )
        start += n
    return out


def run(assembler: FrameAssembler, chunks: list[FrameChunk]) -> list[FrameChunk]:
    out = []
    for c in chunks:
        out += assembler.push(c)
    return out + assembler.finish()


@pytest.mark.parametrize("sizes", [[90], [1] * 90, [7, 13, 40, 30], [45, 45]])
def test_same_rate_passes_frames_through_in_order(sizes: list[int]) -> None:
    root, rot = random_motion(90)
    out = run(FrameAssembler(90, 30.0, max_chunk=30), chunks_of(root, rot, sizes))
    assert [c.start_frame for c in out] == sorted(c.start_frame for c in out)
    assert all(c.nframes <= 30 for c in out)
    got = np.concatenate([c.root_positions for c in out])
    np.testing.assert_allclose(got, root, atol=1e-6)


def test_trims_extra_frames_and_pads_missing_ones() -> None:
    root, rot = random_motion(100)
    out = run(FrameAssembler(60, 30.0), chunks_of(root, rot, [50, 50]))
    assert sum(c.nframes for c in out) == 60
    short = run(FrameAssembler(120, 30.0), chunks_of(root, rot, [50, 50]))
    got = np.concatenate([c.root_positions for c in short])
    assert len(got) == 120
    np.testing.assert_allclose(got[100:], np.repeat(root[99:100], 20, axis=0), atol=1e-6)


@pytest.mark.parametrize("fps", [24.0, 60.0, 50.0])
def test_resampling_across_chunks_matches_the_motion_core(fps: float) -> None:
    root, rot = random_motion(91)
    expected = resample_motion(Motion(SKELETON, rot, root, fps=30.0), fps)
    n = frame_count(90 / 30, fps)
    out = run(FrameAssembler(n, fps), chunks_of(root, rot, [10, 33, 1, 47]))
    got_root = np.concatenate([c.root_positions for c in out])
    got_rot = np.concatenate([c.rotations for c in out])
    assert len(got_root) == n
    m = min(n, expected.nframes)
    np.testing.assert_allclose(got_root[:m], expected.root_positions[:m], atol=1e-5)
    dots = np.abs(np.sum(got_rot[:m] * expected.rotations[:m], axis=-1))
    assert dots.min() > 1 - 1e-5


def test_frame_count() -> None:
    assert frame_count(61.0333333, 30) == 1831
    assert frame_count(2.0, 60) == 120
    assert frame_count(0.0, 30) == 1
