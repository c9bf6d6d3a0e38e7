"""Path planning on the ground plane: visibility graph around obstacles, corner smoothing,
arc-length resampling.

The graph's nodes are the start, every location and points kept `clearance + margin` away
from each obstacle corner (arcs around polygon vertices, circumscribed polygons around
circles); an edge joins two nodes whose straight segment keeps `clearance` from every
obstacle. Shortest paths from the start and from every location (Dijkstra, scipy) are
computed once per scene, so a location-to-location query is a lookup. Only supporting
(tangent) pairs are tested (the reduced visibility graph), with the full graph as a fallback
if that disconnects anything. Smoothing rounds each corner with a quadratic Bezier and
shrinks it wherever the rounded curve would come closer than `clearance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from motioncore import budget
from proto.v1.plan import Scene
from services.scheduler.domain.errors import InvalidScene
from services.scheduler.domain.geometry import (
    ObstacleSet,
    inside_bounds,
    points_clearance,
    segments_free,
)
from services.scheduler.domain.obstacles import obstacle_set, shape_of

NODE_MARGIN_M = 0.1  # extra distance of corner nodes beyond the clearance, metres
CORNER_RADIUS_M = 0.8  # largest corner-rounding cut along each edge, metres
MAX_NODES = 1000  # visibility-graph size limit (start + locations + obstacle corners)
TANGENT_CHUNK = 50_000  # candidate pairs tested for tangency between looks at the time budget
MAX_GRAPH_WORK = 40_000_000  # candidate pairs x obstacle parts (about 1 s worst case here)


def _ring(points: np.ndarray) -> np.ndarray:
    """(k, 6): each ring node with its previous and next ring neighbours (x, z, px, pz, nx, nz)."""
    return np.concatenate([points, np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)], axis=1)


def _corner_nodes(scene: Scene, d: float) -> list[np.ndarray]:
    """Per obstacle ring (obstacles.ObstacleShape.corner_rings), its nodes with ring neighbours, (k, 6)."""
    return [_ring(r) for ob in scene.obstacles for r in shape_of(ob).corner_rings(d)]


def _tangent(u: np.ndarray, v: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """(M,) bool: line u-v supports u's ring at u (both ring neighbours on one side).

    A shortest path bends at a corner node only along such supporting lines (the reduced
    visibility graph); NaN neighbours (start, locations) always pass.
    """
    d = v - u
    p, n = ring[:, 0:2] - u, ring[:, 2:4] - u
    s1 = d[:, 0] * p[:, 1] - d[:, 1] * p[:, 0]
    s2 = d[:, 0] * n[:, 1] - d[:, 1] * n[:, 0]
    return ~(s1 * s2 < -1e-12)


_WORK = "planning paths through the scene"  # what a request's deadline cut, in its 503


def _checked(free: np.ndarray) -> np.ndarray:
    """One chunk of edge tests done: stop here if the request's time budget has run out."""
    budget.check(_WORK)
    return free


@dataclass
class SceneGraph:
    """Visibility graph of one scene with shortest paths from the start and every location."""

    obstacles: ObstacleSet
    clearance_m: float
    nodes: np.ndarray  # (N, 2); node 0 = start, nodes 1..L = scene.locations in order
    src_dist: np.ndarray  # (L + 1, N) shortest path length from fixed node s, metres; inf = none
    src_pred: np.ndarray  # (L + 1, N) int, predecessor of each node on the path from s; < 0 none
    nlocations: int
    free_fixed: np.ndarray  # (L + 1,) bool: start / location clear of obstacles and in bounds
    weights: np.ndarray  # (N, N) symmetric edge lengths, metres; inf = no edge (nor on the diagonal)
    _smoothed: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, scene: Scene, clearance_m: float) -> SceneGraph:
        """Build the graph; pruned to supporting lines first, in full if that disconnects."""
        graph = cls._build(scene, clearance_m, prune=True)
        ok = graph.free_fixed
        fixed = graph.src_dist[np.ix_(ok, np.flatnonzero(ok))]
        if not np.all(np.isfinite(fixed)):  # rare: pruning can cut narrow passages
            graph = cls._build(scene, clearance_m, prune=False)
        return graph

    @classmethod
    def _build(cls, scene: Scene, clearance_m: float, prune: bool) -> SceneGraph:
        obs = obstacle_set(scene)
        fixed = np.asarray(
            [scene.start.position] + [loc.position for loc in scene.locations], dtype=np.float64
        )
        rings = _corner_nodes(scene, clearance_m + NODE_MARGIN_M)
        extra = np.concatenate(rings) if rings else np.zeros((0, 6))
        if len(extra):
            keep = inside_bounds(extra[:, :2], obs, clearance_m) & (
                points_clearance(extra[:, :2], obs) >= clearance_m + 1e-9
            )
            extra = extra[keep]
        budget.check(_WORK)
        nodes = np.concatenate([fixed, extra[:, :2]])
        neighbours = np.concatenate([np.full((len(fixed), 4), np.nan), extra[:, 2:]])
        n = len(nodes)
        # a location out of bounds or in an obstacle gets no edges (reachability.py reports it)
        free_fixed = inside_bounds(fixed, obs) & (points_clearance(fixed, obs) >= clearance_m - 1e-9)
        parts = max(1, len(obs.radii) + len(obs.edge_a))
        if n > MAX_NODES:
            raise InvalidScene(
                f"Malformed scene: too complex for the path planner ({n} graph corners; the "
                f"limit is {MAX_NODES}). Use fewer or simpler obstacles.", "scene.obstacles")
        iu, ju = np.triu_indices(n, k=1)
        usable = np.concatenate([free_fixed, np.ones(n - len(fixed), dtype=bool)])
        keep = usable[iu] & usable[ju]
        iu, ju = iu[keep], ju[keep]
        if prune and len(iu):
            budget.check(_WORK)
            cand = np.concatenate([  # in chunks, each followed by a look at the time budget
                _checked(_tangent(nodes[a], nodes[b], neighbours[a]) & _tangent(nodes[b], nodes[a], neighbours[b]))
                for a, b in ((iu[k : k + TANGENT_CHUNK], ju[k : k + TANGENT_CHUNK])
                             for k in range(0, len(iu), TANGENT_CHUNK))
            ])
            iu, ju = iu[cand], ju[cand]
        budget.check(_WORK)
        work = len(iu) * parts
        if work > MAX_GRAPH_WORK:
            raise InvalidScene(
                f"Malformed scene: too complex for the path planner ({len(iu)} candidate "
                f"edges x {parts} obstacle parts; the limit is {MAX_GRAPH_WORK:.0e}). Use "
                "fewer or simpler obstacles.", "scene.obstacles")
        # every node is >= clearance from every obstacle (corner nodes and fixed ones: filtered
        # above; the start is checked by the scene validation), which `segments_free` relies on;
        # in chunks so that memory stays bounded (pairs x obstacle parts)
        step = max(1, 200_000 // parts)
        ok = np.concatenate([
            _checked(segments_free(nodes[iu[k : k + step]], nodes[ju[k : k + step]], obs, clearance_m))
            for k in range(0, len(iu), step)
        ]) if len(iu) else np.zeros(0, dtype=bool)
        budget.check(_WORK)
        length = np.linalg.norm(nodes[iu] - nodes[ju], axis=1)
        weights = np.full((n, n), np.inf)
        weights[iu[ok], ju[ok]] = np.maximum(length[ok], 1e-9)  # 0 would read as "no edge"
        if len(extra) == 0 and bool(ok.all()):
            dist, pred = direct_paths(weights, len(fixed))
        else:
            dist, pred = dijkstra(weights, np.arange(len(fixed)))
        weights[ju[ok], iu[ok]] = weights[iu[ok], ju[ok]]  # kept symmetric (`route`)
        return cls(obs, clearance_m, nodes, dist, pred, len(scene.locations), free_fixed, weights)

    @staticmethod
    def location_node(index: int) -> int:
        return index + 1

    def distances_to(self, j: int) -> np.ndarray:
        """(N,) shortest distance from every node to fixed node j (start or a location)."""
        return self.src_dist[j]

    def node_path(self, i: int, j: int) -> list[int] | None:
        """Node indices of the shortest path i -> j (one of them fixed), or None if unreachable."""
        nfixed = len(self.src_dist)
        if j < nfixed:  # walk i's predecessors in j's tree: each is the next hop toward j
            if not np.isfinite(self.src_dist[j, i]):
                return None
            out = [i]
            while out[-1] != j:
                out.append(int(self.src_pred[j, out[-1]]))
                if out[-1] < 0 or len(out) > len(self.nodes) + 1:  # pragma: no cover
                    return None
            return out
        if i < nfixed:
            back = self.node_path(j, i)
            return None if back is None else back[::-1]
        raise ValueError("node_path needs the start or a location at one end")

    def polyline(self, i: int, j: int) -> np.ndarray | None:
        path = self.node_path(i, j)
        return None if path is None else self.nodes[path]

    def smoothed(self, i: int, j: int) -> np.ndarray | None:
        """Smoothed dense shortest path i -> j (memoised: a scene's graph is reused)."""
        key = (i, j)
        if key not in self._smoothed:
            poly = self.polyline(i, j)
            self._smoothed[key] = None if poly is None else smooth(self, poly)
        return self._smoothed[key]

    def smoothed_arc(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray, float] | None:
        """`smoothed(i, j)` with its `arc_lengths` and `path_length`, memoised with it (a plan
        walks the same few routes many times)."""
        key = ("arc", i, j)
        if key not in self._smoothed:
            dense = self.smoothed(i, j)
            self._smoothed[key] = None if dense is None else (dense, arc_lengths(dense), path_length(dense))
        return self._smoothed[key]

    def is_free(self, points: np.ndarray) -> bool:
        """All points inside the bounds and at least `clearance` from every obstacle."""
        return bool(
            np.all(inside_bounds(points, self.obstacles))
            and np.all(points_clearance(points, self.obstacles) >= self.clearance_m - 1e-6)
        )

    def route(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The smoothed shortest path (M, 2) from ground point `a` to ground point `b` (2,), both
        free, around the obstacles through the graph's corner nodes; None when either is not
        free or no path joins them (`b` walled in)."""
        a, b = (np.asarray(p, dtype=np.float64).reshape(2) for p in (a, b))
        ends = np.stack([a, b])
        if not self.is_free(ends):
            return None
        if self.polyline_free(ends):
            return ends
        n = len(self.nodes)
        usable = np.concatenate([self.free_fixed, np.ones(n - len(self.free_fixed), dtype=bool)])
        weights = np.full((n + 2, n + 2), np.inf)
        weights[:n, :n] = self.weights
        for k, p in ((n, a), (n + 1, b)):  # a and b join every node they see
            seen = usable & segments_free(np.repeat(p[None, :], n, axis=0), self.nodes, self.obstacles,
                                          self.clearance_m - 1e-6)
            weights[k, :n] = weights[:n, k] = np.where(
                seen, np.maximum(np.linalg.norm(self.nodes - p, axis=1), 1e-9), np.inf)
        dist, pred = dijkstra(weights, np.array([n]))
        if not np.isfinite(dist[0, n + 1]):
            return None
        hops = [n + 1]
        while hops[-1] != n:
            hops.append(int(pred[0, hops[-1]]))
        points = np.concatenate([self.nodes, ends])
        return smooth(self, points[hops[::-1]])

    def polyline_free(self, pts: np.ndarray) -> bool:
        if not self.is_free(pts):
            return False
        if len(pts) < 2:
            return True
        return bool(np.all(segments_free(pts[:-1], pts[1:], self.obstacles,
                                         self.clearance_m - 1e-6)))


NO_PREDECESSOR = -9999  # scipy.sparse.csgraph's value for "no predecessor"


def dijkstra(weights: np.ndarray, sources: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((S, N) shortest distances, (S, N) predecessors) from each of `sources` over the (N, N)
    symmetric `weights` (inf = no edge): scipy's C Dijkstra, imported when first needed (a
    scene without obstacles never needs it, `direct_paths`)."""
    from scipy.sparse.csgraph import shortest_path

    return shortest_path(weights, method="D", directed=False, indices=sources, return_predecessors=True)


def direct_paths(weights: np.ndarray, nsources: int) -> tuple[np.ndarray, np.ndarray]:
    """`dijkstra` from nodes 0..nsources-1 of a graph whose every finite edge is already the
    shortest path between its ends: straight edges of a scene without obstacles (a straight
    line is the shortest way between two points, and the bounds are convex)."""
    sources = np.arange(nsources)
    dist = np.minimum(weights, weights.T)[:nsources]  # either triangle may hold an edge
    dist[sources, sources] = 0.0
    pred = np.where(np.isfinite(dist), sources[:, None], NO_PREDECESSOR)
    pred[sources, sources] = NO_PREDECESSOR
    return dist, pred


def _round_corners(poly: np.ndarray, radii: np.ndarray, per_corner: int = 10) -> np.ndarray:
    """Dense polyline with corner i (1..n-2) replaced by a quadratic Bezier of cut radii[i]."""
    out = [poly[0]]
    t = np.linspace(0.0, 1.0, per_corner)[:, None]
    for i in range(1, len(poly) - 1):
        r = radii[i]
        if r <= 1e-6:
            out.append(poly[i])
            continue
        u0 = poly[i - 1] - poly[i]
        u1 = poly[i + 1] - poly[i]
        a = poly[i] + r * u0 / np.linalg.norm(u0)
        b = poly[i] + r * u1 / np.linalg.norm(u1)
        curve = (1 - t) ** 2 * a + 2 * (1 - t) * t * poly[i] + t**2 * b
        out.extend(curve)
    out.append(poly[-1])
    return np.asarray(out)


def _dedupe(poly: np.ndarray) -> np.ndarray:
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(poly, axis=0), axis=1) > 1e-9
    return poly[keep]


def smooth(graph: SceneGraph, poly: np.ndarray) -> np.ndarray:
    """Corner-rounded dense polyline that keeps the clearance (falls back to sharper corners)."""
    poly = _dedupe(np.asarray(poly, dtype=np.float64))
    if len(poly) < 3:
        return poly
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    radii = np.zeros(len(poly))
    radii[1:-1] = np.minimum(CORNER_RADIUS_M, 0.45 * np.minimum(seg[:-1], seg[1:]))
    for _ in range(5):
        dense = _round_corners(poly, radii)
        if graph.polyline_free(dense):
            return dense
        radii *= 0.5
    return poly


def arc_lengths(dense: np.ndarray) -> np.ndarray:
    """(M,) arc length from dense[0] to each point of the (M, 2) polyline, metres."""
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample(dense: np.ndarray, nframes: int, cum: np.ndarray | None = None) -> np.ndarray:
    """(nframes + 1, 2) points at equal arc length along `dense` (first and last kept exactly);
    `cum`: its `arc_lengths` when known."""
    if cum is None:
        cum = arc_lengths(dense)
    total = cum[-1]
    if total <= 1e-12:
        return np.repeat(dense[:1], nframes + 1, axis=0)
    s = np.linspace(0.0, total, nframes + 1)
    out = np.stack([np.interp(s, cum, dense[:, 0]), np.interp(s, cum, dense[:, 1])], axis=1)
    out[0], out[-1] = dense[0], dense[-1]
    return out


def path_length(dense: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1))) if len(dense) > 1 else 0.0


def wander_loop(graph: SceneGraph, origin: np.ndarray, heading_deg: float, length_m: float) -> np.ndarray:
    """A closed walk of about `length_m` metres from and back to `origin`, clear of obstacles.

    A rounded diamond ahead of the character, tried in 16 directions from its heading and
    shrunk until it fits. Returns a dense polyline; a single point if nothing fits.
    """
    unit = np.array([[0.0, 0.0], [0.7071, 0.7071], [0.0, 1.4142], [-0.7071, 0.7071], [0.0, 0.0]])
    unit_len = path_length(unit)
    size = float(np.clip(length_m / unit_len, 0.3, 3.0))
    origin = np.asarray(origin, dtype=np.float64)
    while size >= 0.25:
        for k in range(16):
            ang = math.radians(heading_deg) + (k // 2 + 1 if k % 2 else -(k // 2)) * (math.pi / 8)
            # rotate the unit shape so its +z axis points along ang (0 = +Z, 90 = +X)
            c, s = math.cos(ang), math.sin(ang)
            rot = np.array([[c, -s], [s, c]])
            pts = origin + size * (unit @ rot)
            if graph.polyline_free(pts):
                return smooth(graph, pts)
        size *= 0.6
    return origin[None, :]


def turn_arc(graph: SceneGraph, origin: np.ndarray, heading_deg: float, length_m: float,
             turn_deg: float) -> np.ndarray | None:
    """A walk of `length_m` metres from `origin` along `heading_deg` whose heading changes
    steadily by `turn_deg` (+ = to the left, i.e. towards larger heading angles), as a
    dense polyline; None when it does not fit clear of obstacles (the caller loops instead)."""
    n = max(8, int(math.ceil(length_m / 0.1)))
    headings = np.radians(heading_deg + turn_deg * (np.arange(n) + 0.5) / n)
    steps = (length_m / n) * np.stack([np.sin(headings), np.cos(headings)], axis=1)
    pts = np.concatenate([np.asarray(origin, dtype=np.float64)[None, :], origin + np.cumsum(steps, axis=0)])
    return pts if graph.polyline_free(pts) else None
