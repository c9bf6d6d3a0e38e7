"""Training is time-bounded, seeded, and leaves a loadable checkpoint with its metadata."""

from __future__ import annotations

import json

import pytest
import torch

from services.blender.domain.checkpoint import load_checkpoint
from services.blender.domain.model import PMTModel
from services.blender.training.train import TrainConfig, model_config, train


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


def test_iteration_weights_sum_to_one_and_favour_the_end():
    from services.blender.training.train import iteration_weights

    assert iteration_weights("mean", 3) == [1 / 3] * 3
    assert iteration_weights("increasing", 3) == [1 / 6, 2 / 6, 3 / 6]
    assert iteration_weights("final", 3) == [0.0, 0.0, 1.0]
    assert iteration_weights("final", 1) == [1.0]
    with pytest.raises(ValueError, match="iteration_weighting"):
        iteration_weights("median", 3)


def test_final_weighting_still_trains_the_first_pass(tmp_path, synth_db):
    """With "final" weighting the loss sees only the last iteration, but the gradient flows
    back through the chain: the step embedding used only by iteration 0 is trained too."""
    out = tmp_path / "pmt.pt"
    cfg = _cfg(iteration_weighting="final", steps=4)
    train(synth_db, cfg, out)
    model, info = load_checkpoint(out, synth_db.skeleton)
    assert info["meta"]["train_config"]["iteration_weighting"] == "final"
    torch.manual_seed(cfg.seed)
    initial = PMTModel(model_config(cfg, synth_db.skeleton.njoints))  # train() starts from this draw
    trained_step0, initial_step0 = model.step_embedding.weight[0], initial.step_embedding.weight[0]
    assert not torch.allclose(trained_step0, initial_step0)
    # rows no iteration uses move only by weight decay: the change above is the gradient's
    unused = slice(cfg.iterations, None)
    torch.testing.assert_close(
        model.step_embedding.weight[unused], initial.step_embedding.weight[unused], atol=1e-5, rtol=0
    )


def test_unknown_iteration_weighting_is_refused_before_training():
    with pytest.raises(ValueError, match="iteration_weighting"):
        TrainConfig(iteration_weighting="median")


def test_fine_tuning_starts_from_the_checkpoint(tmp_path, synth_db):
    first = tmp_path / "first.pt"
    train(synth_db, _cfg(steps=2), first)
    # lr 0: one step changes nothing, so the result is the initial checkpoint's weights and statistics
    again = tmp_path / "again.pt"
    summary = train(synth_db, _cfg(steps=1, lr=0.0, init=str(first)), again)
    a, _ = load_checkpoint(first, synth_db.skeleton)
    b, _ = load_checkpoint(again, synth_db.skeleton)
    for (name, pa), pb in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert torch.equal(pa, pb), name
    assert summary["train_config"]["init"] == str(first)
    with pytest.raises(ValueError, match="not no_pg"):
        train(synth_db, _cfg(steps=1, mode="no_pg", init=str(first)), tmp_path / "x.pt")
    with pytest.raises(ValueError, match="d_model 16, not 32"):
        train(synth_db, _cfg(steps=1, d_model=32, init=str(first)), tmp_path / "y.pt")


def test_training_writes_the_files_the_blender_loads():
    from services.blender.domain.transition_methods import learned_methods
    from services.blender.training.train import variant_file

    for method in learned_methods().values():
        assert variant_file(method.mask_mode.value) == method.checkpoint
    with pytest.raises(ValueError, match="mask mode 'nope'"):
        variant_file("nope")
