"""The obstacle interface: what the planner, the scene checks and the evaluation ask of an
obstacle, with one implementation per kind of proto.v1.plan.Obstacle.

An obstacle is the union of primitives: discs (centre, radius) and simple polygons, (x, z)
metres. From them come, without knowing the kind: the flattened `ObstacleSet` every
vectorised query runs on (geometry.py), `distance`, `contains`, `bounds`, the vertex count of
the size limit, and the default checks. A kind adds only what is its own: its primitives,
and where a default is not the best, the ring of visibility-graph nodes around it
(`corner_rings`) or its checks. Adding a kind is its pydantic model in proto.v1.plan (and the
Obstacle union there) plus its class here, registered with `@register_obstacle(Model)`; the
JSON schema (proto/schemas) is regenerated from the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, get_args

import numpy as np
from pydantic import BaseModel

from proto.v1.plan import CircleObstacle, PolygonObstacle, Scene
from services.scheduler.domain.errors import InvalidScene
from services.scheduler.domain.geometry import ObstacleSet, points_clearance, polygon_area

CIRCLE_SIDES = 16  # sides of the polygon circumscribed about a disc's node ring


def finite(values: list[float], field: str) -> None:
    """Raise InvalidScene naming `field` unless every value is a finite number."""
    if not all(math.isfinite(v) for v in values):
        raise InvalidScene(f"Malformed scene: {field} must hold finite numbers.", field)


def disc_ring(center: np.ndarray, radius: float, d: float) -> np.ndarray:
    """(k, 2) nodes of a polygon circumscribed about the disc grown by d (its sides >= d away)."""
    sides = CIRCLE_SIDES if radius >= 1.0 else CIRCLE_SIDES // 2
    r = (radius + d) / math.cos(math.pi / sides)
    ang = np.arange(sides) * (2 * math.pi / sides)
    return np.asarray(center, dtype=np.float64) + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def polygon_ring(points: np.ndarray, d: float) -> np.ndarray | None:
    """(k, 2) nodes d away from a polygon's convex corners (arcs of <= 45 degree steps), or None.

    Reflex and straight corners get none: shortest paths never bend there.
    """
    pts = np.asarray(points, dtype=np.float64)
    if polygon_area(pts) < 0:
        pts = pts[::-1]  # counter-clockwise: interior on the left of each edge
    n = len(pts)
    arcs = []
    for i in range(n):
        prev, v, nxt = pts[i - 1], pts[i], pts[(i + 1) % n]
        e1, e2 = v - prev, nxt - v
        if e1[0] * e2[1] - e1[1] * e2[0] <= 1e-12:
            continue
        a1 = math.atan2(-e1[0], e1[1])  # outward normal (e_z, -e_x) as an angle in (x, z)
        a2 = math.atan2(-e2[0], e2[1])
        turn = (a2 - a1) % (2 * math.pi)
        k = max(1, math.ceil(turn / (math.pi / 4)))
        radius = d / math.cos(turn / (2 * k))
        ang = a1 + np.arange(k + 1) * (turn / k)
        arcs.append(v + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1))
    return np.concatenate(arcs) if arcs else None


class ObstacleShape:
    """One obstacle's geometry; subclasses give `discs` and `polygons` (either may be empty)."""

    model: ClassVar[type[BaseModel]]

    def __init__(self, spec: BaseModel) -> None:
        self.spec = spec  # the proto model, an instance of `model` (subclasses narrow the type)

    def discs(self) -> np.ndarray:
        """(C, 3) discs (x, z, radius), metres."""
        return np.zeros((0, 3))

    def polygons(self) -> list[np.ndarray]:
        """Simple polygons, (k >= 3, 2) each, either winding, metres."""
        return []

    # ------------------------------------------------------------ derived from the primitives

    def corner_rings(self, d: float) -> list[np.ndarray]:
        """Rings of visibility-graph nodes d away from the obstacle, (k, 2) each, in ring order.

        The default rings every primitive; nodes that fall inside another primitive's grown
        area are dropped by the graph (every node is checked for clearance).
        """
        rings = [disc_ring(c[:2], float(c[2]), d) for c in self.discs()]
        rings += [r for r in (polygon_ring(p, d) for p in self.polygons()) if r is not None]
        return rings

    def obstacle_set(self, bounds_min: np.ndarray | None = None, bounds_max: np.ndarray | None = None) -> ObstacleSet:
        return obstacle_set_of([self], bounds_min, bounds_max)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) signed distance of ground points (N, 2) to the obstacle, metres (< 0 inside)."""
        return points_clearance(points, self.obstacle_set())

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: points inside the obstacle grown by `margin` metres."""
        return self.distance(points) < margin

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (2,), hi (2,)) of the obstacle's bounding box."""
        d = self.discs()
        pts = [d[:, :2] - d[:, 2:], d[:, :2] + d[:, 2:], *self.polygons()]
        allp = np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in pts])
        return allp.min(axis=0), allp.max(axis=0)

    def nvertices(self) -> int:
        """Polygon vertices (the scene's size limit counts them)."""
        return sum(len(p) for p in self.polygons())

    def check(self, field: str) -> None:
        """Raise InvalidScene (naming `field`) for geometry pydantic cannot reject."""
        finite([float(v) for v in np.ravel(self.discs())], field)
        for p in self.polygons():
            finite([float(v) for v in np.ravel(p)], field)
            if abs(polygon_area(np.asarray(p, dtype=np.float64))) < 1e-6:
                raise InvalidScene(f"Malformed scene: {field} encloses no area.", field)


_SHAPES: dict[str, type[ObstacleShape]] = {}


def _kind_of(model: type[BaseModel]) -> str:
    kinds = get_args(model.model_fields["kind"].annotation)
    if len(kinds) != 1:
        raise ValueError(f"{model.__name__}.kind must be a one-value Literal (the union's discriminator)")
    return str(kinds[0])


def register_obstacle(model: type[BaseModel]) -> Callable[[type[ObstacleShape]], type[ObstacleShape]]:
    """Decorator: `cls` is the geometry of the proto model `model` (keyed by its `kind`)."""

    def wrap(cls: type[ObstacleShape]) -> type[ObstacleShape]:
        cls.model = model
        _SHAPES[_kind_of(model)] = cls
        return cls

    return wrap


def unregister_obstacle(kind: str) -> None:
    """Remove a kind (tests that register a toy one take it out again)."""
    _SHAPES.pop(kind, None)


def obstacle_kinds() -> list[str]:
    return list(_SHAPES)


def shape_of(obstacle: BaseModel | Mapping[str, Any]) -> ObstacleShape:
    """The geometry of one obstacle: a proto model, or its JSON dict (as the evaluation reads scenes)."""
    kind = obstacle["kind"] if isinstance(obstacle, Mapping) else getattr(obstacle, "kind", None)
    cls = _SHAPES.get(str(kind))
    if cls is None:
        raise InvalidScene(f"Malformed scene: unknown obstacle kind {kind!r}; known: {', '.join(_SHAPES)}.",
                           "scene.obstacles")
    spec = cls.model.model_validate(obstacle) if isinstance(obstacle, Mapping) else obstacle
    return cls(spec)


def obstacle_set_of(
    shapes: list[ObstacleShape], bounds_min: np.ndarray | None = None, bounds_max: np.ndarray | None = None
) -> ObstacleSet:
    """Flatten shapes into the arrays the vectorised queries run on (discs, polygon edges)."""
    discs = [s.discs() for s in shapes]
    polys = [np.asarray(p, dtype=np.float64) for s in shapes for p in s.polygons()]
    d = np.concatenate(discs).reshape(-1, 3) if discs else np.zeros((0, 3))
    return ObstacleSet(
        centers=d[:, :2].copy(),
        radii=d[:, 2].copy(),
        edge_a=np.concatenate(polys).reshape(-1, 2) if polys else np.zeros((0, 2)),
        edge_b=np.concatenate([np.roll(p, -1, axis=0) for p in polys]).reshape(-1, 2) if polys else np.zeros((0, 2)),
        edge_poly=np.concatenate([np.full(len(p), k) for k, p in enumerate(polys)]).astype(np.int64)
        if polys else np.zeros(0, dtype=np.int64),
        npolys=len(polys),
        bounds_min=np.asarray(bounds_min if bounds_min is not None else [-np.inf, -np.inf], dtype=np.float64),
        bounds_max=np.asarray(bounds_max if bounds_max is not None else [np.inf, np.inf], dtype=np.float64),
    )


def obstacle_set(scene: Scene) -> ObstacleSet:
    """The scene's obstacles flattened, with its bounds."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in (scene.bounds.min, scene.bounds.max))
    return obstacle_set_of([shape_of(o) for o in scene.obstacles], lo, hi)


# ---------------------------------------------------------------------------- the v1 kinds


@register_obstacle(CircleObstacle)
class Circle(ObstacleShape):
    spec: CircleObstacle

    def discs(self) -> np.ndarray:
        return np.array([[*self.spec.center, self.spec.radius]], dtype=np.float64)

    def check(self, field: str) -> None:
        finite(self.spec.center + [self.spec.radius], field)


@register_obstacle(PolygonObstacle)
class Polygon(ObstacleShape):
    spec: PolygonObstacle

    def polygons(self) -> list[np.ndarray]:
        return [np.asarray(self.spec.points, dtype=np.float64)]

    def check(self, field: str) -> None:
        finite([c for p in self.spec.points for c in p], field + ".points")
        if abs(polygon_area(self.polygons()[0])) < 1e-6:
            raise InvalidScene(f"Malformed scene: {field}.points enclose no area.", field + ".points")
