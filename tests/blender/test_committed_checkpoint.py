"""The committed checkpoints load on the real database and blend real clips."""

from __future__ import annotations

import numpy as np
import pytest

from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef
from services.blender.domain import load_blender
from services.blender.settings import BlenderSettings
from services.blender.training.evaluate import evaluate_blend, summarise


@pytest.fixture(scope="module")
def committed_blender(motion_db):
    return load_blender(motion_db, BlenderSettings(blender_threads=0))


@pytest.mark.fulldb
def test_committed_checkpoints_blend_real_clips(motion_db, committed_blender):
    blender = committed_blender
    assert set(blender.methods) >= {"pmt", "pmt_no_pg", "pmt_no_pg_no_dam"}
    assert blender.checkpoint_info["size_bytes"] < 8_000_000
    ids = [c.id for c in motion_db.clips if c.nframes >= 80][:3]
    segs = [
        BlendSegment(clip=ClipRef(db_version=motion_db.version, clip_id=cid, start=0, stop=80), segment_index=i)
        for i, cid in enumerate(ids)
    ]
    for method in ("pmt", "pmt_no_pg", "interpolation"):
        chunks = list(blender.blend_stream(segs, method, 30))
        assert sum(c.nframes for c in chunks) == 240
        assert all(np.isfinite(c.rotations).all() and np.isfinite(c.root_positions).all() for c in chunks)


@pytest.mark.fulldb
def test_committed_pmt_beats_interpolation_and_both_ablations(committed_blender):
    """The issue's quality target on fresh validation windows (seed 1, not the card's seed 0).

    Mean L2P over 30-70 frames at most 0.6 of linear/slerp's, and below both ablations at
    every length from 15 up: progressive generation and the dynamic mask each help.
    """
    methods = ["interpolation", "pmt", "pmt_no_pg", "pmt_no_pg_no_dam"]
    table = evaluate_blend(committed_blender, lengths=(15, 30, 45, 60, 70), per_length=64, seed=1, methods=methods)
    summary = summarise(table)
    assert summary["pmt"]["ratio_to_interpolation"] <= 0.6, summary
    for ablation in ("pmt_no_pg", "pmt_no_pg_no_dam"):
        for n in ("15", "30", "45", "60", "70"):
            assert table["pmt"][n]["l2p"] < table[ablation][n]["l2p"], (ablation, n, table)
