"""The obstacle interface: a kind registered in one place (its proto model and its shape) is
checked, planned around and scored like the built-in ones; the built-in shapes agree with
the geometry they replaced."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from evaluation.story_metrics import obstacle_mask
from proto.v1.plan import SCENE_CONFIG, CircleObstacle, Point2, PolygonObstacle, Scene
from services.scheduler.domain import Scheduler
from services.scheduler.domain.errors import InvalidScene
from services.scheduler.domain.obstacles import (
    ObstacleShape,
    obstacle_kinds,
    register_obstacle,
    shape_of,
    unregister_obstacle,
)


class WallObstacle(BaseModel):
    """Toy kind: a straight wall from a to b, `thickness` thick, with round ends."""

    model_config = SCENE_CONFIG

    kind: Literal["wall"]
    a: Point2
    b: Point2
    thickness: float = Field(gt=0)


class WallScene(Scene):
    """The Scene with the toy in its union (what proto's union would say once it is added there)."""

    model_config = ConfigDict(extra="forbid")

    obstacles: list[Annotated[CircleObstacle | PolygonObstacle | WallObstacle, Field(discriminator="kind")]] = []


@pytest.fixture()
def wall_kind():
    @register_obstacle(WallObstacle)
    class Wall(ObstacleShape):
        spec: WallObstacle

        def discs(self) -> np.ndarray:
            r = self.spec.thickness / 2
            return np.array([[*self.spec.a, r], [*self.spec.b, r]])

        def polygons(self) -> list[np.ndarray]:
            a, b = np.asarray(self.spec.a, float), np.asarray(self.spec.b, float)
            u = (b - a) / np.linalg.norm(b - a)
            n = np.array([-u[1], u[0]]) * self.spec.thickness / 2
            return [np.stack([a + n, b + n, b - n, a - n])]

    yield Wall
    unregister_obstacle("wall")


def wall_scene(start=(0.0, -8.0)) -> WallScene:
    # a 12 m wall across the middle: from the start the gate is straight behind it
    return WallScene.model_validate({
        "name": "walled", "bounds": {"min": [-10, -10], "max": [10, 10]},
        "start": {"position": list(start), "facing": 0},
        "locations": [{"name": "gate", "position": [0, 8]}],
        "obstacles": [{"kind": "wall", "a": [-6, 0], "b": [6, 0], "thickness": 0.4}],
    })


def test_the_planner_walks_around_a_registered_kind(wall_kind) -> None:
    scene = wall_scene()
    scheduler = Scheduler()
    plan = scheduler.plan("He walks to the gate.", scene)
    path = np.asarray(next(s for s in plan.segments if s.kind == "locomotion").path)
    wall = shape_of(scene.obstacles[0])
    assert np.linalg.norm(path[-1] - [0, 8]) < 0.3
    # every sample keeps the clearance from the wall, so the path goes round one of its ends
    assert wall.distance(path).min() >= scheduler.settings.scheduler_clearance_m - 1e-3
    assert np.abs(path[:, 0]).max() > 6.0
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert length > 16.0 + 1.0  # longer than the straight 16 m through it


def test_the_metric_counts_frames_in_a_registered_kind(wall_kind) -> None:
    wall = {"kind": "wall", "a": [-6, 0], "b": [6, 0], "thickness": 0.4}
    hip = np.array([[0, 0], [0, 0.3], [6.15, 0.05], [0, 1.0], [7.0, 0], [-6.3, 0]])
    # inside; within the 0.15 m growth; in the round end; clear; clear; within the end's growth
    assert obstacle_mask(hip, [wall]).tolist() == [True, True, True, False, False, True]
    assert obstacle_mask(hip, [wall], growth_m=0.0).tolist() == [True, False, True, False, False, False]


def test_scene_checks_use_the_interface(wall_kind) -> None:
    assert "wall" in obstacle_kinds()
    with pytest.raises(InvalidScene, match="inside an obstacle") as err:
        Scheduler().plan("He walks to the gate.", wall_scene(start=(3.0, 0.0)))
    assert err.value.field == "scene.start.position"
    bad = wall_scene()
    bad.obstacles[0].a = [float("nan"), 0.0]
    with pytest.raises(InvalidScene, match="finite") as err:
        Scheduler().plan("He walks to the gate.", bad)
    assert err.value.field == "scene.obstacles[0]"


def test_an_unregistered_kind_is_a_scene_error_naming_the_obstacles() -> None:
    with pytest.raises(InvalidScene, match="unknown obstacle kind 'wall'") as err:
        shape_of({"kind": "wall", "a": [0, 0], "b": [1, 0], "thickness": 0.2})
    assert err.value.field == "scene.obstacles"


def test_built_in_shapes_measure_as_their_definitions() -> None:
    circle = shape_of(CircleObstacle(kind="circle", center=[1.0, 2.0], radius=0.5))
    square = shape_of(PolygonObstacle(kind="polygon", points=[[0, 0], [0, 2], [2, 2], [2, 0]]))
    pts = np.array([[1.0, 2.0], [1.0, 3.0], [4.0, 2.0]])
    np.testing.assert_allclose(circle.distance(pts), [-0.5, 0.5, 2.5])
    np.testing.assert_allclose(square.distance(np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0]])),
                               [-1.0, 1.0, np.sqrt(2)])
    assert square.contains(np.array([[1.9, 1.9], [2.1, 1.0]])).tolist() == [True, False]
    assert square.contains(np.array([[2.1, 1.0]]), margin=0.2).tolist() == [True]
    lo, hi = circle.bounds()
    np.testing.assert_allclose([*lo, *hi], [0.5, 1.5, 1.5, 2.5])
    assert (circle.nvertices(), square.nvertices()) == (0, 4)
    # the graph's node rings: outside the obstacle by the margin asked for
    for shape in (circle, square):
        for ring in shape.corner_rings(0.3):
            assert shape.distance(ring).min() >= 0.3 - 1e-9
