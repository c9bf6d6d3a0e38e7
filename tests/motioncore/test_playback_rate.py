"""Playing a clip at a rate (motioncore.playback_rate): durations scale, the first pose and the
last stay, rotations are slerped, the feet's contact pattern keeps its order and scales in time."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore import CANONICAL_FPS
from motioncore.contacts import foot_contacts
from motioncore.playback_rate import (
    playback_times,
    played_frames,
    retime_motion,
    sample_facings_deg,
    sample_positions,
    sample_rotations,
)
from motioncore.rotations import quat_angle_between, yaw_quat

FPS = CANONICAL_FPS


def _stepping_foot(nframes: int = 61, period: int = 20) -> np.ndarray:
    """(T, 1, 3) a foot that lifts for the second half of every `period` frames while the body
    walks forward at 1 m/s: planted (height 0, still) in the first half."""
    t = np.arange(nframes)
    phase = (t % period) / period
    lift = np.where(phase >= 0.5, np.sin((phase - 0.5) * 2 * np.pi) * 0.15, 0.0)
    stride = np.floor(t / period) * period + np.clip(phase - 0.5, 0.0, None) * 2 * period
    return np.stack([np.zeros(nframes), lift, stride / FPS * 1.0], axis=-1)[:, None, :]


def _runs(mask: np.ndarray) -> list[tuple[bool, int]]:
    """(value, length) of the runs of a boolean sequence."""
    out: list[tuple[bool, int]] = []
    for v in mask:
        if out and out[-1][0] == bool(v):
            out[-1] = (bool(v), out[-1][1] + 1)
        else:
            out.append((bool(v), 1))
    return out


@pytest.mark.parametrize("rate", [0.75, 1.3])
def test_duration_scales_and_the_ends_are_kept(rate: float) -> None:
    nframes_in = 61
    available = played_frames(nframes_in, rate)
    assert (available - 1) * rate <= nframes_in - 1 < available * rate  # as many as fit, no more
    assert available == pytest.approx(nframes_in / rate, abs=1.5)
    yaw = np.linspace(0.0, 170.0, nframes_in)
    rotations = np.stack([yaw_quat(yaw), yaw_quat(-yaw)], axis=1)  # (T, 2, 4)
    root = np.stack([np.zeros(nframes_in), np.full(nframes_in, 0.9), np.arange(nframes_in) / FPS], axis=-1)
    last = played_frames(nframes_in, rate)
    end_rate = (nframes_in - 1) / (last - 1)  # the rate that lands exactly on the last frame
    rot, pos = retime_motion(rotations, root, end_rate, last)
    assert rot.shape == (last, 2, 4) and pos.shape == (last, 3)
    np.testing.assert_allclose(pos[0], root[0])
    np.testing.assert_allclose(pos[-1], root[-1], atol=1e-9)
    assert float(np.max(quat_angle_between(rot[0], rotations[0]))) < 1e-6
    assert float(np.max(quat_angle_between(rot[-1], rotations[-1]))) < 1e-6
    # the ground speed is the rate times the clip's
    speed = (pos[-1, 2] - pos[0, 2]) / ((last - 1) / FPS)
    assert speed == pytest.approx(end_rate * 1.0, rel=1e-6)


def test_rotations_are_slerped_not_blended_componentwise() -> None:
    a, b = yaw_quat(np.array([0.0])), yaw_quat(np.array([160.0]))
    q = np.stack([a, b])  # (2, 1, 4)
    mid = sample_rotations(q, np.array([0.5]))
    assert float(quat_angle_between(mid[0], yaw_quat(np.array([80.0])))[0]) < 1e-6
    assert np.allclose(np.linalg.norm(mid, axis=-1), 1.0)
    # across the wrap the facing goes the short way (179 -> -179 passes 180, not 0)
    assert sample_facings_deg(np.array([179.0, -179.0]), np.array([0.5]))[0] == pytest.approx(180.0)


@pytest.mark.parametrize("rate", [0.75, 1.3])
def test_the_feet_keep_their_contact_pattern(rate: float) -> None:
    foot = _stepping_foot()
    times = playback_times(played_frames(len(foot), rate), rate)
    played = sample_positions(foot, times)
    before = _runs(foot_contacts(foot, FPS, np.array([0.02]))[:, 0])
    after = _runs(foot_contacts(played, FPS, np.array([0.02]))[:, 0])
    assert len(before) >= 5  # planted and lifted alternate several times
    # the same alternation of planted and lifted, each phase lasting about 1 / rate as long
    assert [v for v, _ in after] == [v for v, _ in before]
    for (_, n0), (_, n1) in zip(before[1:-1], after[1:-1], strict=True):
        assert n1 == pytest.approx(n0 / rate, abs=1.5)


def test_bad_rates_and_times_are_named() -> None:
    with pytest.raises(ValueError, match="positive rate"):
        playback_times(10, 0.0)
    with pytest.raises(ValueError, match="positive rate"):
        played_frames(10, float("nan"))
    with pytest.raises(ValueError, match=r"source times must lie in \[0, 4\]"):
        sample_positions(np.zeros((5, 3)), np.array([0.0, 4.5]))
    with pytest.raises(ValueError, match=r"\(T, J, 4\)"):
        sample_rotations(np.zeros((5, 4)), np.array([0.0]))
