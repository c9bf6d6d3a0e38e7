"""Training augmentation (services.blender.training.augment): speed changes read the right
source frames, mirrored windows come from the mirrored takes, bad settings name the option."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from motioncore.rotations import quat_angle_between
from services.blender.training.augment import Augmentation, source_frames, time_warped
from services.blender.training.train import TrainConfig, WindowSampler, train


def _arrays(n: int = 40):
    rng = np.random.default_rng(0)
    rot = rng.normal(size=(n, 3, 4))
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    root = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    contacts = (rng.random((n, 4)) > 0.5).astype(float)
    return rot, root, contacts


def test_speed_one_is_the_captured_frames_and_two_skips_every_other():
    rot, root, contacts = _arrays()
    r, p, c = time_warped(rot, root, contacts, 5, 10, 1.0)
    assert np.allclose(p, root[5:15]) and np.allclose(c, contacts[5:15])
    assert np.degrees(quat_angle_between(r, rot[5:15])).max() < 1e-6
    r, p, c = time_warped(rot, root, contacts, 5, 10, 2.0)
    assert np.allclose(p, root[5:25:2]) and np.allclose(c, contacts[5:25:2])
    assert source_frames(10, 2.0) == 19 and source_frames(10, 1.0) == 10 and source_frames(10, 0.8) == 9


def test_half_speed_interpolates_between_frames():
    rot, root, contacts = _arrays()
    _, p, _ = time_warped(rot, root, contacts, 0, 5, 0.5)
    assert np.allclose(p[1], (root[0] + root[1]) / 2) and np.allclose(p[2], root[1])


def test_bad_settings_are_refused_naming_them():
    with pytest.raises(ValueError, match="mirror"):
        Augmentation(mirror=1.5)
    with pytest.raises(ValueError, match="speed range"):
        TrainConfig(speed_min=1.3, speed_max=1.1)


def test_cli_names_the_bad_option():
    from storymotion.cli import build_cli

    app = build_cli()
    result = CliRunner().invoke(app, ["train", "blender", "--speed", "fast"])
    assert result.exit_code == 2 and "--speed" in result.output
    result = CliRunner().invoke(app, ["train", "blender", "--mirror", "2"])
    assert result.exit_code == 2 and "--mirror" in result.output


def test_mirrored_and_sped_up_windows(synth_db):
    ids = list(range(len(synth_db.clips)))
    plain = WindowSampler(synth_db, ids, 4, 20, seed=0)
    mirrored = WindowSampler(synth_db, ids, 4, 20, seed=0, augmentation=Augmentation(mirror=1.0))
    windows, truth = mirrored.sample(6, 8)
    assert len(windows) == 6 and all(len(t[0]) == 8 for t in truth)
    # every mirrored window's hips path is the reflection (x -> -x) of a captured stretch
    xs = set(np.round(-plain.root[:, 0], 6))
    assert all(np.round(w.context_root[0, 0], 6) in xs for w in windows)
    fast = WindowSampler(synth_db, ids, 4, 20, seed=0, augmentation=Augmentation(speed_min=1.5, speed_max=1.5))
    windows, _ = fast.sample(4, 8)
    step_fast = np.mean([np.linalg.norm(np.diff(w.context_root, axis=0), axis=-1).mean() for w in windows])
    windows, _ = plain.sample(4, 8)
    step_plain = np.mean([np.linalg.norm(np.diff(w.context_root, axis=0), axis=-1).mean() for w in windows])
    assert step_fast > 1.2 * step_plain


def test_training_with_augmentation_runs(tmp_path, synth_db):
    cfg = TrainConfig(d_model=16, nlayers=1, nheads=2, d_ff=32, batch_size=4, steps=2, max_minutes=1.0,
                      mirror=0.5, speed_min=0.8, speed_max=1.25)
    summary = train(synth_db, cfg, tmp_path / "pmt.pt")
    assert summary["steps"] == 2 and summary["train_config"]["mirror"] == 0.5


def test_cli_names_init_when_the_checkpoint_does_not_fit(tmp_path):
    from storymotion.cli import build_cli

    shipped = "services/blender/checkpoints/pmt.pt"  # d_model 128
    result = CliRunner().invoke(build_cli(), ["train", "blender", "--variants", "pmt", "--init", shipped,
                                              "--d-model", "64", "--out-dir", str(tmp_path), "--steps", "1"])
    said = " ".join(result.output.replace("│", " ").split())  # the error box wraps lines
    assert result.exit_code == 2 and "--init" in said and "d_model 128, not 64" in said, said
