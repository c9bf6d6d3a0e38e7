"""The committed checkpoints load on the real database and blend real clips."""

from __future__ import annotations

import numpy as np
import pytest

from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef
from services.blender.domain import load_blender
from services.blender.settings import BlenderSettings


@pytest.mark.fulldb
def test_committed_checkpoints_blend_real_clips(motion_db):
    blender = load_blender(motion_db, BlenderSettings(blender_threads=0))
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
