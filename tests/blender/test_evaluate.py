"""The blending table: its shape, and sanity of the numbers on synthetic data."""

from __future__ import annotations

import pytest

from motioncore.bvh import motion_to_bvh, write_bvh
from motioncore.skeleton import Motion
from services.blender.domain import Blender
from services.blender.training.evaluate import evaluate_blend, sample_windows, summarise
from tests.blender.conftest import synthetic_clip, synthetic_skeleton, tiny_model


def _clips(n=3, nframes=80):
    import numpy as np

    return [(*synthetic_clip(nframes, seed), np.zeros((nframes, 4))) for seed in range(n)]


def test_windows_are_fixed_by_the_seed():
    a, ta = sample_windows(_clips(), 15, 10, seed=3)
    b, _ = sample_windows(_clips(), 15, 10, seed=3)
    assert len(a) == 10 and all((x.context_root == y.context_root).all() for x, y in zip(a, b, strict=True))
    assert a[0].nmissing == 15 and ta[0][0].shape == (15, 21, 4) and ta[0].after_root.shape == (1, 3)


def _write_folder(folder, skeleton, n=3):
    folder.mkdir()
    for seed in range(n):
        rot, root = synthetic_clip(90, seed)
        motion = Motion(skeleton, rot, root, fps=30.0)
        (folder / f"take_{seed:03d}.bvh").write_text(write_bvh(motion_to_bvh(motion, unit_scale=100.0)))


def test_table_from_a_bvh_folder(tmp_path, synth_db, settings):
    _write_folder(tmp_path / "bvh", synth_db.skeleton)
    blender = Blender(synth_db, tiny_model(), settings)
    table = evaluate_blend(blender, tmp_path / "bvh", lengths=(5, 30), per_length=6)
    for method in ("zero_velocity", "interpolation", "inertialization", "pmt"):
        for n in ("5", "30"):
            row = table[method][n]
            assert set(row) == {"l2p", "l2q", "foot_sliding", "pj", "auj", "seam_jerk"}
            assert all(v >= 0 for v in row.values())
    # holding a pose is worse than interpolating on smooth travelling motion, more so when long
    assert table["zero_velocity"]["30"]["l2p"] > table["interpolation"]["30"]["l2p"]
    assert table["interpolation"]["30"]["l2p"] > table["interpolation"]["5"]["l2p"]
    assert table["_meta"]["windows_per_length"] == {"5": 6, "30": 6}
    summary = summarise(table)
    assert summary["pmt"]["ratio_to_interpolation"] > 0
    # holding the pose then jumping to the target pops at the seam; the real motion does not
    truth = table["ground_truth"]["30"]
    assert truth["l2p"] == 0.0 and truth["pj"] > 0 and truth["seam_jerk"] > 0
    assert table["zero_velocity"]["30"]["seam_jerk"] > 5 * truth["seam_jerk"]
    assert table["zero_velocity"]["30"]["auj"] > table["interpolation"]["30"]["auj"]
    assert summary["zero_velocity"]["seam_jerk_to_ground_truth"]["30"] > 5


def test_smoothness_of_the_real_frames_is_scored_on_the_stencils_around_the_gap(synth_db):
    import numpy as np

    from services.blender.training.evaluate import _jerk_curves, _smoothness

    windows, truth = sample_windows(_clips(), 15, 4, seed=0)
    real = [(t.rot, t.root) for t in truth]
    gen, gt = _jerk_curves(synth_db, windows, truth, real)
    assert gen.shape == gt.shape == (4, 18) and np.allclose(gen, gt)  # the truth scores as the truth
    row = _smoothness(gt, float(gt.mean()), 30.0)
    assert row["pj"] >= row["seam_jerk"] > 0 and row["auj"] >= 0


def test_bvh_folder_of_another_skeleton_is_refused(tmp_path, synth_db, settings):
    import numpy as np

    offsets = np.asarray(synth_db.skeleton.offsets).copy()
    offsets[7, 0] = 0.5
    _write_folder(tmp_path / "bvh", synthetic_skeleton(offsets), n=1)
    with pytest.raises(ValueError, match="skeleton"):
        evaluate_blend(Blender(synth_db, None, settings), tmp_path / "bvh", lengths=(5,), per_length=2)
