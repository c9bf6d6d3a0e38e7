"""Stated speeds reached by playing clips faster or slower (segment_walker's playback rate),
through the real pipeline: the rate stays within the configured limits, beyond them a warning
names the segment and the speed it reaches, and a segment with no stated speed plays as captured."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from evaluation.language import Prompt
from evaluation.language_checks import net_displacement
from evaluation.language_frames import (
    FrameLevel,
    displacement_in_start_frame,
    motion_from_result,
    travel_speed_frames,
)
from services.retrieval.domain.config import load_config

CONFIG = load_config(Path(__file__).resolve().parents[2] / "services" / "retrieval" / "config.yaml")


def _generate(pipeline, tmp_path: Path, text: str) -> tuple[dict, float | None]:
    level = FrameLevel(pipeline)
    result = level.generate(Prompt("speed", "speeds", "validation", text, None, {}), tmp_path)
    return result, travel_speed_frames(motion_from_result(result, level.skeleton, level.thighs))


def _rates(result: dict) -> list[float | None]:
    return [p["clip"].get("rate") for p in result["picks"]]


def test_a_slow_backward_walk_is_played_slower_within_the_limits(real_pipeline, tmp_path) -> None:
    result, measured = _generate(real_pipeline, tmp_path, "a person walks slowly backwards for 4 metres")
    wanted = result["plan"]["segments"][0]["speed_mps"]
    rates = [r for r in _rates(result) if r is not None]
    assert rates and all(CONFIG.matching.rate_min - 1e-9 <= r <= CONFIG.matching.rate_max + 1e-9 for r in rates)
    warnings = [w for p in result["picks"] for w in p.get("warnings", []) if "the limit" in w]
    if not warnings:  # the clips reach the pace within the limits
        assert measured == pytest.approx(wanted, rel=0.15)
        return
    # the database's one "walk backwards" take moves at about 1.2 m/s: 0.75x is as slow as it plays
    assert warnings[0].startswith("segment 0 ('walk backwards'): ")
    reached = float(re.search(r"about ([0-9.]+) m/s", warnings[0]).group(1))
    assert reached > wanted and measured == pytest.approx(reached, rel=0.15)


def test_a_timed_run_ends_on_its_clock_near_its_end(real_pipeline, tmp_path) -> None:
    result, measured = _generate(real_pipeline, tmp_path, "a person runs at 10 km/h for 20 metres")
    assert any(r is not None for r in _rates(result))
    assert measured == pytest.approx(10 / 3.6, rel=0.05)


def test_a_timed_run_with_no_stated_speed_ends_at_its_plans_end(real_pipeline, tmp_path) -> None:
    # it starts from standing: played as captured it ends about 0.19 m short of its route's end
    level = FrameLevel(real_pipeline)
    result = level.generate(Prompt("speed", "speeds", "validation", "a person runs forward for 3 seconds", None, {}),
                            tmp_path)
    motion = motion_from_result(result, level.skeleton, level.thighs)
    assert all("speed_source" not in s for s in result["plan"]["segments"])  # no speed was stated
    rates = [r for r in _rates(result) if r is not None]
    assert rates and all(CONFIG.matching.rate_min - 1e-9 <= r <= CONFIG.matching.rate_max + 1e-9 for r in rates)
    assert not [w for p in result["picks"] for w in p.get("warnings", []) if "the limit" in w]
    reached = np.array(displacement_in_start_frame(motion.hip, motion.plan.start_facing))
    assert float(np.linalg.norm(reached - np.array(net_displacement(motion.plan)))) <= 0.15


def test_a_walk_at_its_own_pace_is_not_retimed(real_pipeline, tmp_path) -> None:
    result, _ = _generate(real_pipeline, tmp_path, "a person walks forward 3 metres")
    assert all(r is None for r in _rates(result))
    assert all("rate" not in p["clip"] for p in result["picks"])  # serialised as before the rate existed
    assert all("speed_source" not in s for s in result["plan"]["segments"])


def test_the_blender_reads_a_retimed_clip_from_its_first_frame(motion_db) -> None:
    from motiondb.database import clip_ref_motion

    clip = next(c for c in range(motion_db.nclips) if motion_db.clip(c).nframes > 40)
    played = clip_ref_motion(motion_db, clip, 5, 5 + 12, 0.0, (0.0, 0.0), [(0.0, 0.0, 0.0)] * 15, rate=0.8)
    captured = motion_db.clip_motion(clip, 5, 5 + 13)
    assert played.nframes == 15
    assert played.root_positions[0] == pytest.approx(captured.root_positions[0])
    # output frame 5 shows clip frame 5 + 4 (5 * 0.8), output frame 10 clip frame 5 + 8
    assert played.root_positions[5] == pytest.approx(captured.root_positions[4])
    assert played.root_positions[10] == pytest.approx(captured.root_positions[8])
