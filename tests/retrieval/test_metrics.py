"""motioncore.metrics: physics error (floating + penetration) and trajectory error."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.metrics import foot_rest_heights, physics_error, trajectory_error


def test_planted_feet_have_no_physics_error() -> None:
    rest = np.array([0.1, 0.04])
    heights = np.tile(rest, (50, 1))
    heights[::2, 0] += 0.3  # one foot swings; the other stays planted
    assert physics_error(heights, rest)["physics_error_m"] == pytest.approx(0.0)


def test_floating_and_penetration_add_up() -> None:
    rest = np.array([0.1, 0.04])
    heights = np.tile(rest, (4, 1))
    heights[0] += 0.05  # whole body 5 cm up: floating
    heights[1] -= 0.02  # 2 cm into the ground: penetration
    out = physics_error(heights, rest)
    assert out["floating_m"] == pytest.approx(0.05 / 4)
    assert out["penetration_m"] == pytest.approx(0.02 / 4)
    assert out["physics_error_m"] == pytest.approx(0.07 / 4)


def test_rest_heights_are_the_planted_median() -> None:
    heights = np.array([[0.1, 0.5], [0.12, 0.04], [0.5, 0.05], [0.11, 0.03]])
    contacts = np.array([[1, 0], [1, 1], [0, 1], [1, 1]])
    np.testing.assert_allclose(foot_rest_heights(heights, contacts), [0.11, 0.04])


def test_trajectory_error_is_the_mean_ground_distance() -> None:
    target = np.zeros((3, 2))
    hip = np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 1.0]])
    assert trajectory_error(target, hip) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        trajectory_error(target, hip[:2])
