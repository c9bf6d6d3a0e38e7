"""Training is time-bounded, seeded, and leaves a loadable checkpoint with its metadata."""

from __future__ import annotations

import json

from services.blender.domain.checkpoint import load_checkpoint
from services.blender.domain.train import TrainConfig, train


def _cfg(**kw) -> TrainConfig:
    base = dict(d_model=16, nlayers=2, nheads=2, d_ff=32, batch_size=4, steps=3, max_minutes=2.0, log_every=1)
    return TrainConfig(**{**base, **kw})


def test_a_few_steps_write_a_checkpoint(tmp_path, synth_db):
    out, log = tmp_path / "pmt.pt", tmp_path / "train.log"
    summary = train(synth_db, _cfg(), out, log)
    assert summary["steps"] == 3 and summary["db_version"] == synth_db.version and not summary["partial"]
    model, info = load_checkpoint(out, synth_db.skeleton)
    assert info["meta"]["quick_validation"] and info["config"]["d_model"] == 16
    assert float(model.x_std.min()) > 0  # normalisation measured on training windows
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["step"] for r in records if "step" in r and "event" not in r] == [1, 2, 3]


def test_time_budget_stops_training(tmp_path, synth_db):
    summary = train(synth_db, _cfg(steps=None, max_minutes=0.02, mode="no_pg"), tmp_path / "m.pt")
    assert 0 < summary["steps"] < 1000 and summary["train_seconds"] < 30
