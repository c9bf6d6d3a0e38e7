"""The path follower's kernels on synthetic clips and routes (no database)."""

from __future__ import annotations

import numpy as np
import pytest

from services.retrieval.domain.path_follower import FollowParams, FollowState, Route, follow

FPS = 30.0


def straight_clip(nframes: int, speed_mps: float, heading_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(origins (n + 1, 2), facings (n + 1,)) of a clip walking straight at `speed_mps`."""
    a = np.deg2rad(heading_deg)
    t = np.arange(nframes + 1) / FPS
    origin = np.stack([np.sin(a) * speed_mps * t, np.cos(a) * speed_mps * t], axis=1)
    return origin, np.full(nframes + 1, heading_deg)


def line_route(length: float, lateral: float = 0.0, samples: int = 200) -> Route:
    z = np.linspace(0.0, length, samples)
    return Route(np.stack([np.full(samples, lateral), z], axis=1), np.zeros(samples))


def placed_positions(result) -> np.ndarray:
    return np.array([[s.x, s.z] for s in result.states])


def test_a_clip_already_on_its_route_is_not_corrected() -> None:
    origin, facing = straight_clip(60, 1.3)
    result = follow(origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), line_route(10.0), FollowParams())
    np.testing.assert_allclose(placed_positions(result), origin, atol=1e-9)
    np.testing.assert_allclose(result.transforms, 0.0, atol=1e-9)  # rotation 0, translation 0


def test_an_offset_hip_is_pulled_onto_the_route_within_bounds() -> None:
    params = FollowParams()
    origin, facing = straight_clip(90, 1.3)
    # the route runs 0.6 m to the side: the clamp holds the hip at 0.15 m at once, the pull closes the rest
    result = follow(origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), line_route(10.0, lateral=0.6), params)
    pos = placed_positions(result)
    lateral = np.abs(pos[:, 0] - 0.6)
    assert lateral[1:].max() <= params.max_distance_m + 1e-9
    assert lateral[-1] < 0.01
    # a pull of at most half the clip's speed (plus the standing allowance) a frame, outside the clamp's first frame
    steps = np.abs(np.diff(pos[1:, 0]))
    assert steps.max() <= params.max_velocity_ratio * 1.3 / FPS + params.min_adjust_mps / FPS + 1e-9


def test_turns_start_and_stop_smoothly_and_reach_the_route_facing() -> None:
    params = FollowParams()
    origin, facing = straight_clip(120, 1.3, heading_deg=0.0)
    route = Route(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([90.0, 90.0]))  # the route heads +X
    result = follow(origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), route, params)
    rotation = np.array([s.rotation for s in result.states])
    rate = np.diff(rotation)
    assert np.abs(rate).max() <= params.max_turn_dps / FPS + 1e-9
    assert np.abs(np.diff(rate)).max() <= params.max_turn_accel_dps2 / FPS**2 + 1e-9
    assert result.states[-1].facing == pytest.approx(90.0, abs=2.0)


def test_progress_never_goes_back_and_never_stalls() -> None:
    params = FollowParams()
    # a clip that stands still: progress is led on at the minimum rate
    origin, facing = straight_clip(60, 0.0)
    result = follow(origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), line_route(10.0), params, speed_mps=1.2)
    progress = np.array([s.progress for s in result.states])
    assert np.all(np.diff(progress) >= params.min_progress_ratio * 1.2 / FPS - 1e-9)


def test_arrival_stops_at_the_first_frame_within_the_radius() -> None:
    origin, facing = straight_clip(120, 1.3)
    route = line_route(2.0)
    result = follow(
        origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), route, FollowParams(), arrival_radius_m=0.1, speed_mps=1.3
    )
    assert result.arrived_at is not None
    last = result.states[result.arrived_at - 1]
    assert np.hypot(last.x - 0.0, last.z - 2.0) <= 0.1
    before = result.states[result.arrived_at - 2]
    assert np.hypot(before.x - 0.0, before.z - 2.0) > 0.1


def test_an_action_is_held_at_its_place_and_turned_to_its_facing() -> None:
    # a "dance" that drifts 1 m sideways in 3 s
    n = 90
    origin = np.stack([np.linspace(0.0, 1.0, n + 1), np.zeros(n + 1)], axis=1)
    facing = np.zeros(n + 1)
    place = Route(np.array([[0.0, 0.0]]), np.array([180.0]))
    result = follow(
        origin, facing, FollowState(0.0, 0.0, 0.0, 0.0), place, FollowParams(), target_facing=180.0, clamp_m=0.25
    )
    pos = placed_positions(result)
    assert np.linalg.norm(pos, axis=1).max() <= 0.25 + 1e-9
    assert abs(result.states[-1].facing) == pytest.approx(180.0, abs=2.0)


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match="n \\+ 1"):
        follow(np.zeros((1, 2)), np.zeros(1), FollowState(0, 0, 0, 0), line_route(1.0), FollowParams())
    with pytest.raises(ValueError, match="N >= 1"):
        Route(np.zeros((0, 2)), np.zeros(0))


def test_the_pace_pull_keeps_a_slow_clip_near_the_wanted_pace_within_its_bound() -> None:
    origin, facing = straight_clip(90, 1.0)  # the clip walks 1.0 m/s, the plan wants 1.3
    start = FollowState(0.0, 0.0, 0.0, 0.0)
    free = follow(origin, facing, start, line_route(10.0), FollowParams(), speed_mps=1.3)
    paced = follow(origin, facing, start, line_route(10.0), FollowParams(pace_ratio=0.25), speed_mps=1.3)
    z_free, z_paced = free.states[-1].z, paced.states[-1].z
    assert z_free == pytest.approx(3.0, abs=1e-6)  # 90 frames at 1.0 m/s: no pace, no pull
    assert 3.0 < z_paced <= 3.0 * 1.25 + 1e-6  # pulled ahead, by at most a quarter of its own speed


def test_a_clip_faster_than_its_timed_route_stops_once_past_the_end() -> None:
    origin, facing = straight_clip(90, 2.0)  # 3 s at 2 m/s on a 2 m route, no arrival radius (on the clock)
    state = FollowState(0.0, 0.0, 0.0, 0.0)
    held = follow(origin, facing, state, line_route(2.0), FollowParams())
    assert held.arrived_at is None and placed_positions(held)[-1, 1] == pytest.approx(2.15, abs=1e-6)  # at the clamp
    stopped = follow(origin, facing, state, line_route(2.0), FollowParams(), stop_past_end=True)
    assert stopped.arrived_at is not None and stopped.arrived_at < 35
    assert placed_positions(stopped)[stopped.arrived_at - 1, 1] == pytest.approx(2.0, abs=2.0 / FPS + 1e-6)


def test_a_facing_offset_lets_a_clip_travel_along_a_route_its_facing_does_not() -> None:
    from services.retrieval.domain.travel_offset import (
        clip_travel_angle_deg,
        planned_travel_angle_deg,
        travel_offset_deg,
    )

    # a "walk sideways to the left" take that walks 20 deg left of its facing, on a route 90 deg left
    origin, facing = straight_clip(120, 1.0, heading_deg=20.0)
    facing[:] = 0.0
    travel = clip_travel_angle_deg(origin[:31], facing[:31])
    assert travel == pytest.approx(20.0)
    route = Route(np.array([[0.0, 0.0], [4.0, 0.0]]), np.array([0.0, 0.0]))  # facing +Z, travelling +X (its left)
    assert planned_travel_angle_deg(route.points, route.facings) == pytest.approx(90.0)
    offset = travel_offset_deg(travel, 90.0, min_deg=25.0)
    assert offset == pytest.approx(70.0)
    state = FollowState(0.0, 0.0, 0.0, 0.0)
    dragged = placed_positions(follow(origin, facing, state, route, FollowParams()))
    walked = placed_positions(follow(origin, facing, state, route, FollowParams(), facing_offset_deg=offset))
    assert np.abs(dragged[-30:, 1]).min() > 0.14  # held to the plan's facing: it rides the clamp
    assert np.abs(walked[-30:, 1]).max() < 0.03 and walked[-1, 0] > dragged[-1, 0]  # on the route, further along
    assert travel_offset_deg(4.0, 90.0, 25.0) == 86.0  # a forward walk on a sideways route turns
    assert travel_offset_deg(-27.0, 0.0, 25.0) == 0.0  # a forward walk's turning clip keeps the facing
    assert travel_offset_deg(170.0, 180.0, 25.0) == 0.0 and travel_offset_deg(None, 90.0, 25.0) == 0.0
    # a square's side: the facing trails the path at its corner, the median of the steps does not
    side = np.stack([np.linspace(0, 4, 41), np.zeros(41)], axis=1)
    square = np.concatenate([side, side[1:, ::-1] * [1, 1] + [4, 0]])  # +X, then +Z from (4, 0)
    facings = np.concatenate([np.full(41, 90.0), np.linspace(60.0, 0.0, 40)])
    assert abs(planned_travel_angle_deg(square, facings)) < 25.0
    assert clip_travel_angle_deg(np.zeros((10, 2)), np.zeros(10)) is None  # standing: no direction
