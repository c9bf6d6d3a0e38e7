"""Path planning: clearance, bounds, endpoints, around concave obstacles, random scenes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from proto.v1.plan import Scene
from services.scheduler.domain import Scheduler, UnreachableLocation
from services.scheduler.domain.geometry import (
    inside_bounds,
    obstacle_set,
    points_clearance,
    segments_clearance,
)
from services.scheduler.domain.paths import SceneGraph, path_length, resample, smooth


def _scene(obstacles, locations, start=(-9.0, -9.0)) -> Scene:
    return Scene.model_validate({
        "name": "t", "bounds": {"min": [-10, -10], "max": [10, 10]},
        "start": {"position": list(start), "facing": 0},
        "locations": [{"name": f"l{i}", "position": list(p)} for i, p in enumerate(locations)],
        "obstacles": obstacles,
    })


def test_segment_clearance_against_circle_and_polygon():
    scene = _scene([{"kind": "circle", "center": [0, 0], "radius": 1.0},
                    {"kind": "polygon", "points": [[3, -1], [5, -1], [5, 1], [3, 1]]}], [[0, 5]])
    obs = obstacle_set(scene)
    d = segments_clearance(np.array([[-5, 2.0], [-5, 0.0], [4, -5]]),
                           np.array([[5, 2.0], [-2, 0.0], [4, 5]]), obs)
    assert d[0] == pytest.approx(1.0)  # passes 2 m from the circle centre, 1 m from the square
    assert d[1] == pytest.approx(1.0)  # stops 2 m short of the centre
    assert d[2] == 0.0  # crosses the square
    p = points_clearance(np.array([[4.0, 0.0], [0.0, 0.0], [0.0, 3.0]]), obs)
    assert p[0] < 0 and p[1] == pytest.approx(-1.0) and p[2] == pytest.approx(2.0)


def test_path_goes_around_a_concave_u_and_keeps_clearance():
    # a U open to the north; the goal is inside the U's mouth from the south: go around
    u = [[-4, 0], [4, 0], [4, 4], [3, 4], [3, 1], [-3, 1], [-3, 4], [-4, 4]]
    scene = _scene([{"kind": "polygon", "points": u}], [[0, 3]], start=(0, -5))
    graph = SceneGraph.build(scene, 0.3)
    dense = graph.smoothed(0, 1)
    assert dense is not None
    obs = obstacle_set(scene)
    samples = resample(dense, 300)
    assert np.all(points_clearance(samples, obs) >= 0.3 - 1e-6)
    assert np.all(segments_clearance(dense[:-1], dense[1:], obs) >= 0.3 - 1e-6)
    assert np.linalg.norm(samples[-1] - [0, 3]) < 1e-9
    assert path_length(dense) > 8.0 + 2 * 4.0 * 0.9  # had to go round an arm of the U


def test_smoothing_never_cuts_into_obstacles():
    scene = _scene([{"kind": "circle", "center": [0, 0], "radius": 3.0}], [[0, 5]], start=(0, -5))
    graph = SceneGraph.build(scene, 0.3)
    dense = graph.smoothed(0, 1)
    assert graph.polyline_free(dense)
    assert smooth(graph, graph.polyline(0, 1)).shape[1] == 2


def test_unreachable_location_is_an_error(scheduler: Scheduler, walled):
    with pytest.raises(UnreachableLocation) as info:
        scheduler.plan("He walks to the vault.", walled)
    assert info.value.field == "scene.locations[0].position" and "'vault'" in info.value.message
    plan = scheduler.plan("He walks to the yard.", walled)  # the open one works, with a warning
    assert plan.segments[-1].location == "yard"
    assert plan.warnings == [
        "Location 'vault' (scene.locations[0].position) is enclosed by obstacles: no path leads there "
        "from the start; nobody can reach it (this story does not go there)."]


@st.composite
def random_scenes(draw):
    n = draw(st.integers(0, 6))
    obstacles = []
    for _ in range(n):
        cx, cz = draw(st.floats(-7, 7)), draw(st.floats(-7, 7))
        if draw(st.booleans()):
            obstacles.append({"kind": "circle", "center": [cx, cz], "radius": draw(st.floats(0.2, 2.0))})
        else:
            w, h = draw(st.floats(0.3, 3.0)), draw(st.floats(0.3, 3.0))
            obstacles.append({"kind": "polygon", "points": [[cx, cz], [cx + w, cz], [cx + w, cz + h], [cx, cz + h]]})
    return obstacles


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_scenes(), st.lists(st.tuples(st.floats(-9.5, 9.5), st.floats(-9.5, 9.5)), min_size=2, max_size=4))
def test_random_scenes_paths_are_valid(obstacles, goals):
    scene = _scene(obstacles, [[-9.5, -9.5]], start=(-9.5, -9.5))
    obs = obstacle_set(scene)
    free = [g for g in goals if points_clearance(np.array([g]), obs)[0] >= 0.3]
    if not free:
        return
    scene = _scene(obstacles, free, start=(9.5, 9.5))
    graph = SceneGraph.build(scene, 0.3)
    for j in range(len(free)):
        dense = graph.smoothed(0, j + 1)
        if dense is None:
            continue  # enclosed: the scheduler reports UnreachableLocation
        samples = resample(dense, 200)
        assert np.all(inside_bounds(samples, obs))
        assert np.all(points_clearance(samples, obs) >= 0.3 - 1e-6)
        assert np.all(segments_clearance(dense[:-1], dense[1:], obs) >= 0.3 - 1e-6)
        assert np.linalg.norm(samples[-1] - np.asarray(free[j])) < 1e-6


def test_start_on_a_location_needs_no_walk(scheduler):
    scene = {"name": "s", "bounds": {"min": [-5, -5], "max": [5, 5]},
             "start": {"position": [1, 1], "facing": 90},
             "locations": [{"name": "spot", "position": [1, 1], "facing": 180},
                           {"name": "far", "position": [-4, -4]}]}
    plan = scheduler.plan("He walks to the spot and bows. Then he runs to the far corner.", scene)
    assert [(s.action, s.location) for s in plan.segments] == [("bow", "spot"), ("run", "far")]
    assert plan.segments[0].facing == [180.0]
    assert any("Already at spot" in w for w in plan.warnings)


def test_a_scene_without_obstacles_needs_no_dijkstra_and_gets_the_same_paths():
    from services.scheduler.domain.paths import dijkstra, direct_paths

    rng = np.random.default_rng(3)
    scene = _scene([], rng.uniform(-9, 9, size=(6, 2)).tolist() + [[30.0, 0.0]])  # the last is out of bounds
    graph = SceneGraph.build(scene, 0.3)
    assert not graph.free_fixed[-1] and np.allclose(graph.weights, graph.weights.T)
    upper = np.triu(graph.weights)
    upper[upper == 0] = np.inf
    dist, pred = dijkstra(upper, np.arange(len(graph.nodes)))
    assert np.array_equal(graph.src_dist, dist) and np.array_equal(graph.src_pred, pred)
    assert np.array_equal(direct_paths(upper, 3)[1], pred[:3])


def test_a_route_between_two_free_points_goes_around_and_keeps_clearance():
    scene = _scene([{"kind": "circle", "center": [0, 0], "radius": 1.0},
                    {"kind": "polygon", "points": [[3, -4], [4, -4], [4, 4], [3, 4]]}], [])
    graph = SceneGraph.build(scene, 0.3)
    route = graph.route(np.array([0.0, -5.0]), np.array([6.0, 2.0]))
    assert route is not None and np.allclose(route[0], [0, -5]) and np.allclose(route[-1], [6, 2])
    assert graph.polyline_free(route) and path_length(route) > np.hypot(6, 7)
    straight = graph.route(np.array([-5.0, -5.0]), np.array([-5.0, 5.0]))
    assert straight is not None and len(straight) == 2  # nothing in the way: the straight line
    assert graph.route(np.array([0.0, -5.0]), np.array([0.0, 0.5])) is None  # the end is in the circle
