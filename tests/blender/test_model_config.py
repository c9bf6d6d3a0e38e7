"""One set of PMT hyperparameters: the shipped checkpoints' config, which the code's defaults
(PMTConfig, TrainConfig, `storymotion train blender`) are, and which a load checks field by field."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest
import torch

from services.blender.domain.checkpoint import CheckpointError, info_config, load_checkpoint
from services.blender.domain.model_config import PMT_DEFAULTS, PMTConfig

CHECKPOINTS = Path(__file__).resolve().parents[2] / "services" / "blender" / "checkpoints"


def test_the_codes_defaults_are_the_shipped_checkpoints_config() -> None:
    card = json.loads((CHECKPOINTS / "card.json").read_text())
    for name, entry in card["checkpoints"].items():
        shipped = torch.load(CHECKPOINTS / entry["file"], map_location="cpu", weights_only=True)["config"]
        assert shipped == entry["config"], name  # the card says what the file holds
        assert PMTConfig.from_dict(shipped) == PMTConfig(njoints=shipped["njoints"], mode=shipped["mode"]), name


def test_training_starts_from_the_same_architecture() -> None:
    from services.blender.training.train import TrainConfig, model_config

    assert model_config(TrainConfig(), 21) == PMTConfig(njoints=21)
    assert {k: PMT_DEFAULTS[k] for k in ("d_model", "nlayers", "nheads", "d_ff", "iterations")} == {
        k: asdict(TrainConfig())[k] for k in ("d_model", "nlayers", "nheads", "d_ff", "iterations")}


@pytest.mark.parametrize(("change", "said"), [
    ({"nlayers": None}, "has no 'nlayers'"),
    ({"layers": 3}, "does not know: layers"),
    ({"nheads": "4"}, "nheads must be a positive integer"),
    ({"d_model": 0}, "d_model must be a positive integer"),
    ({"mode": "pmt_v2"}, "mode must be one of pmt, no_pg, no_pg_no_dam"),
])
def test_a_config_that_is_not_the_networks_is_refused_naming_the_field(change: dict, said: str) -> None:
    config = PMTConfig(njoints=21).to_dict()
    for k, v in change.items():
        if v is None:
            config.pop(k)
        else:
            config[k] = v
    with pytest.raises(CheckpointError, match=said):
        info_config(Path("x.pt"), {"config": config})


def test_weights_of_another_depth_than_their_config_fail_clearly(tmp_path: Path) -> None:
    """A checkpoint whose config says 3 layers over weights of 4 is named as such, not loaded."""
    data = torch.load(CHECKPOINTS / "pmt.pt", map_location="cpu", weights_only=True)
    data["config"] = {**data["config"], "nlayers": 3}
    torch.save(data, tmp_path / "pmt.pt")
    with pytest.raises(CheckpointError, match="its weights do not fit its own config"):
        load_checkpoint(tmp_path / "pmt.pt")
