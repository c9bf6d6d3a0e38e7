"""The playback rate of a locomotion step (services.retrieval.domain.retiming): limited,
rounded to whole clip frames, and the step's ground track resampled at it."""

from __future__ import annotations

import numpy as np
import pytest

from services.retrieval.domain.retiming import (
    RateLimits,
    clip_speed,
    retimed_ground,
    step_frames_at,
    step_rate,
    whole_frames_rate,
)

LIMITS = RateLimits(0.75, 1.3, 0.03)
FPS = 30


def test_the_rate_is_the_speed_ratio_within_the_limits() -> None:
    assert step_rate(0.9, 1.0, LIMITS) == (pytest.approx(0.9), pytest.approx(0.9))
    assert step_rate(0.54, 1.2, LIMITS) == (0.75, 0.75)  # 0.45 wanted: the lower limit
    assert step_rate(3.0, 2.0, LIMITS) == (1.3, 1.3)
    assert step_rate(1.02, 1.0, LIMITS)[0] == 1.0  # within the tolerance: as captured


@pytest.mark.parametrize("rate", [0.75, 0.8123, 0.9647, 1.07, 1.3])
def test_a_step_covers_whole_clip_frames_within_the_limits(rate: float) -> None:
    got = whole_frames_rate(rate, 15, LIMITS)
    covered = got * 15
    assert covered == pytest.approx(round(covered), abs=1e-9)
    assert LIMITS.low - 1e-9 <= got <= LIMITS.high + 1e-9
    assert abs(got - rate) <= 1 / 15 + 1e-9  # within a clip frame over the step (half of one inside the limits)
    assert whole_frames_rate(1.0, 15, LIMITS) == 1.0


def test_the_ground_track_is_resampled_and_stays_in_the_clip() -> None:
    origin = np.stack([np.zeros(40), np.arange(40) / FPS], axis=-1)  # 1 m/s along +Z
    facing = (np.linspace(170.0, 190.0, 40) + 180.0) % 360.0 - 180.0  # crosses 180: interpolated the short way
    assert clip_speed(origin, 0, 40, FPS, FPS) == pytest.approx(1.0)
    assert clip_speed(origin, 39, 40, FPS, FPS) is None
    n = step_frames_at(40, 1.3)
    assert n * 1.3 <= 39 < (n + 1) * 1.3
    ground, turned = retimed_ground(origin, facing, n, 1.3)
    assert ground.shape == (n + 1, 2) and turned.shape == (n + 1,)
    assert np.diff(ground[:, 1]) * FPS == pytest.approx(np.full(n, 1.3))
    assert np.all(np.abs(turned) >= 170.0 - 1e-9)
