"""Feature layout and character-space features, on synthetic data (no database)."""

from __future__ import annotations

import numpy as np
import pytest

from services.retrieval.domain.features import (
    GROUPS,
    LAYOUT,
    NFEATURES,
    OFFSETS,
    TRAJECTORY_COLUMNS,
    column_weights,
    group_columns,
    normalisation,
    trajectory_features,
)


def test_layout_is_contiguous_and_groups_partition_the_columns() -> None:
    assert sum(f.size for f in LAYOUT) == NFEATURES
    at = 0
    for f in LAYOUT:
        assert OFFSETS[f.name] == slice(at, at + f.size)
        at += f.size
    cols = np.concatenate([group_columns(g) for g in GROUPS])
    assert sorted(cols.tolist()) == list(range(NFEATURES))


def test_walking_straight_ahead_has_forward_trajectory() -> None:
    origin, facing = np.array([[0.0, 0.0]]), np.array([0.0])
    future = np.array([[[0.0, 0.5], [0.0, 1.0], [0.0, 1.5]]])
    traj = trajectory_features(origin, facing, future, np.zeros((1, 3)))[0]
    np.testing.assert_allclose(traj[:6], [0, 0.5, 0, 1.0, 0, 1.5], atol=1e-12)
    np.testing.assert_allclose(traj[6:], [0, 1] * 3, atol=1e-12)


@pytest.mark.parametrize("angle", [30.0, -90.0, 135.0, 180.0])
def test_trajectory_features_do_not_depend_on_where_the_clip_was_captured(angle: float) -> None:
    rng = np.random.default_rng(3)
    origin = rng.normal(size=(1, 2))
    facing = rng.uniform(-180, 180, size=1)
    future = origin[:, None, :] + rng.normal(size=(1, 3, 2))
    future_facing = rng.uniform(-180, 180, size=(1, 3))
    base = trajectory_features(origin, facing, future, future_facing)
    # rotate the whole scene about +Y by `angle` and shift it: character space is unchanged
    from motioncore.character import rotate_ground

    shift = np.array([3.0, -7.0])
    moved = trajectory_features(
        rotate_ground(origin, angle) + shift,
        facing + angle,
        rotate_ground(future, angle) + shift,
        future_facing + angle,
    )
    np.testing.assert_allclose(moved, base, atol=1e-9)


def test_turning_right_points_the_future_direction_to_plus_x() -> None:
    traj = trajectory_features(np.zeros((1, 2)), np.zeros(1), np.zeros((1, 3, 2)), np.full((1, 3), 90.0))[0]
    np.testing.assert_allclose(traj[6:8], [1.0, 0.0], atol=1e-12)


def test_normalisation_gives_each_group_unit_total_variance() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5000, NFEATURES)) * rng.uniform(0.01, 10, size=NFEATURES)
    mean, scale = normalisation(x.astype(np.float32), np.ones(5000, dtype=bool))
    z = (x - mean) / scale
    for group in GROUPS:
        cols = group_columns(group)
        # every dim of a group shares one scale, so relative magnitudes inside it survive
        assert len(set(np.round(scale[cols], 6))) == 1
        total = z[:, cols].var(axis=0).sum()
        assert 0.3 < total < 3.0


def test_column_weights_square_to_the_profile() -> None:
    profile = {"lower": 1.0, "trajectory": 4.0, "upper": 0.25, "learned": 0.0}
    w = column_weights(profile)
    assert np.allclose(w[TRAJECTORY_COLUMNS] ** 2, 4.0)
    assert np.allclose(w[group_columns("learned")], 0.0)


def test_the_shipped_config_loads_and_bad_profiles_are_refused(tmp_path) -> None:
    import yaml

    from services.retrieval.domain.config import load_config
    from services.retrieval.settings import DEFAULT_CONFIG

    config = load_config(DEFAULT_CONFIG)
    assert config.profiles["locomotion"]["trajectory"] > config.profiles["action"]["trajectory"]
    raw = yaml.safe_load(DEFAULT_CONFIG.read_text())
    del raw["profiles"]["action"]["upper"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError, match="profiles.action"):
        load_config(bad)
