"""Checkpoints: round trip, and a skeleton other than the database's is refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from services.blender.domain import CheckpointError, load_blender
from services.blender.domain.checkpoint import load_checkpoint, save_checkpoint, skeleton_mismatch
from tests.blender.conftest import NAMES, OFFSETS, PARENTS, make_db, synthetic_skeleton, tiny_model


def test_round_trip_keeps_weights_and_metadata(tmp_path):
    model = tiny_model("no_pg")
    path = tmp_path / "m.pt"
    save_checkpoint(path, model, synthetic_skeleton(), "v-test", {"steps": 3})
    loaded, info = load_checkpoint(path, synthetic_skeleton())
    assert info["db_version"] == "v-test" and info["meta"]["steps"] == 3 and loaded.cfg == model.cfg
    x = torch.randn(1, 20, 134)
    torch.testing.assert_close(loaded(x, torch.tensor([8]))[-1], model(x, torch.tensor([8]))[-1])


def test_mismatched_skeleton_is_refused(tmp_path, settings):
    folder = settings.blender_checkpoint_dir
    offsets = np.array(OFFSETS, dtype=float)
    offsets[14, 0] *= 1.2  # a longer shin
    save_checkpoint(folder / "pmt.pt", tiny_model(), synthetic_skeleton(offsets), "other", {})
    db = make_db(tmp_path / "db")
    with pytest.raises(CheckpointError, match="another skeleton.*rest offsets"):
        load_blender(db, settings)


def test_mismatched_joint_names_are_described():
    from motioncore.skeleton import Skeleton

    renamed = Skeleton(tuple(n.upper() for n in NAMES), PARENTS, np.asarray(OFFSETS, dtype=float))
    assert "joint names differ" in skeleton_mismatch(synthetic_skeleton(), renamed)
    assert skeleton_mismatch(synthetic_skeleton(), synthetic_skeleton()) is None


def test_missing_checkpoint_is_a_clear_error(tmp_path, settings):
    with pytest.raises(CheckpointError, match="no blender checkpoint"):
        load_blender(make_db(tmp_path / "db"), settings)


def test_loader_loads_model_and_available_ablations(tmp_path, settings):
    db = make_db(tmp_path / "db")
    folder = settings.blender_checkpoint_dir
    save_checkpoint(folder / "pmt.pt", tiny_model(), db.skeleton, db.version, {"parameters": 1})
    save_checkpoint(folder / "pmt_no_pg_no_dam.pt", tiny_model("no_pg_no_dam"), db.skeleton, db.version, {})
    blender = load_blender(db, settings)
    assert blender.methods == ["zero_velocity", "interpolation", "inertialization", "pmt", "pmt_no_pg_no_dam"]
    assert blender.checkpoint_info["size_bytes"] > 0
