"""Scene loading and the semantic checks pydantic cannot express; every error names its field."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import ValidationError

from proto.v1.errors import field_path
from proto.v1.plan import Scene
from services.scheduler.domain.errors import InvalidScene
from services.scheduler.domain.geometry import inside_bounds, points_clearance
from services.scheduler.domain.locations import normalize_name
from services.scheduler.domain.obstacles import finite, obstacle_set_of, shape_of

MAX_POLYGON_VERTICES = 2000  # all polygons together


def load_scene(scene: Scene | dict[str, Any] | str, clearance_m: float) -> Scene:
    """Validate a scene (model, dict or JSON text) and check its geometry.

    Raises InvalidScene whose `field` is the path of the first offending field (field_path).
    """
    if not isinstance(scene, Scene):
        try:
            if isinstance(scene, str | bytes):
                scene = Scene.model_validate_json(scene)
            else:
                scene = Scene.model_validate(scene)
        except ValidationError as exc:
            err = exc.errors()[0]
            field = field_path(err["loc"], "scene")
            raise InvalidScene(f"Malformed scene: {field}: {err['msg']}.", field) from exc
    check_scene(scene, clearance_m)
    return scene


def check_scene(scene: Scene, clearance_m: float) -> None:
    lo, hi = scene.bounds.min, scene.bounds.max
    finite(lo + hi, "scene.bounds")
    if not (lo[0] < hi[0] and lo[1] < hi[1]):
        raise InvalidScene("Malformed scene: bounds.min must be below bounds.max on x and z.",
                           "scene.bounds")
    if (hi[0] - lo[0]) * (hi[1] - lo[1]) > 1e6:
        raise InvalidScene("Malformed scene: bounds larger than 1 km^2 are not supported.",
                           "scene.bounds")
    shapes = [shape_of(ob) for ob in scene.obstacles]
    nvertices = sum(shape.nvertices() for shape in shapes)
    if nvertices > MAX_POLYGON_VERTICES:
        raise InvalidScene(
            f"Malformed scene: obstacles have {nvertices} polygon vertices; the limit is "
            f"{MAX_POLYGON_VERTICES}.", "scene.obstacles")
    for i, shape in enumerate(shapes):
        shape.check(f"scene.obstacles[{i}]")
    obs = obstacle_set_of(shapes, np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64))

    def check_point(p: list[float], field: str, what: str) -> None:
        finite(p + [0.0], field)
        arr = np.asarray([p], dtype=np.float64)
        if not inside_bounds(arr, obs)[0]:
            raise InvalidScene(f"Malformed scene: {what} {p} lies outside the bounds.", field)
        clear = float(points_clearance(arr, obs)[0])
        if clear < clearance_m:
            where = "inside an obstacle" if clear < 0 else f"{clear:.2f} m from an obstacle"
            raise InvalidScene(
                f"Malformed scene: {what} {p} is {where}; it needs {clearance_m:.2f} m clearance.",
                field,
            )

    check_point(scene.start.position, "scene.start.position", "the start position")
    finite([scene.start.facing], "scene.start.facing")
    for name, start in (scene.starts or {}).items():  # characters' own starts (proto.v1.cast)
        check_point(start.position, f"scene.starts.{name}.position", f"the start of {name}")
        finite([start.facing], f"scene.starts.{name}.facing")
    seen: dict[str, int] = {}
    for i, loc in enumerate(scene.locations):
        # a place inside an obstacle or out of bounds is the story's problem only if it goes
        # there (reachability.py: 422 then, a plan warning otherwise)
        finite(loc.position + [0.0], f"scene.locations[{i}].position")
        if loc.facing is not None:
            finite([loc.facing], f"scene.locations[{i}].facing")
        for j, name in enumerate([loc.name, *loc.aliases]):
            field = f"scene.locations[{i}].name" if j == 0 else f"scene.locations[{i}].aliases[{j - 1}]"
            key = normalize_name(name)
            if not key:
                raise InvalidScene(f"Malformed scene: {field} is empty.", field)
            if key in seen and seen[key] != i:
                other = scene.locations[seen[key]].name
                raise InvalidScene(
                    f"Malformed scene: {field} '{name}' is also a name of '{other}'.", field
                )
            seen[key] = i
