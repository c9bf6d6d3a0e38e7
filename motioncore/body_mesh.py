"""A simple body for a skeleton: one ellipsoid per bone, rigidly skinned, in the rest pose.

Enough for an engine or a web player to show a character rather than a stick figure: each
bone (a joint to its child) gets an ellipsoid around it, bound with weight 1 to the joint
(the mesh moves with the bone); the hands, toes and head, which have no child, get one that
carries on the bone before them (the head a sphere above the neck). Radii come from the
joints' roles (motioncore.body.Body) and grow with the leg length; a skeleton whose roles
cannot be found gets radii from its bone lengths. The torso is wider (along the rest pose's
+-X) than deep.

Arrays (float32 / uint16 / uint32, as glTF stores them): positions (V, 3) metres in the rest
pose, normals (V, 3) unit, joints (V, 4) joint indices, weights (V, 4) summing to 1, indices
(3F,) counter-clockwise seen from outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motioncore.body import Body, find_body
from motioncore.rig import RetargetError, Rig

RINGS, SEGMENTS = 8, 14  # latitude bands and longitude steps of each ellipsoid
REFERENCE_LEG_M = 0.8  # the leg (thigh + shin) the radii below are for


@dataclass(frozen=True)
class BodyMesh:
    positions: np.ndarray  # (V, 3) float32, metres, rest pose
    normals: np.ndarray  # (V, 3) float32
    joints: np.ndarray  # (V, 4) uint16
    weights: np.ndarray  # (V, 4) float32
    indices: np.ndarray  # (3F,) uint32

    @property
    def nvertices(self) -> int:
        return int(self.positions.shape[0])


def _unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) of a UV sphere, poles on +-Z, and its triangles (F, 3)."""
    theta = np.linspace(0.0, np.pi, RINGS + 1)  # from +Z to -Z
    phi = np.linspace(0.0, 2 * np.pi, SEGMENTS + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    verts = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
    tris = []
    for r in range(RINGS):
        for s in range(SEGMENTS):
            a, b = r * (SEGMENTS + 1) + s, (r + 1) * (SEGMENTS + 1) + s
            if r > 0:
                tris.append((a, b, a + 1))
            if r < RINGS - 1:
                tris.append((a + 1, b, b + 1))
    return verts, np.asarray(tris, dtype=np.int64)


_SPHERE, _TRIS = _unit_sphere()


def _ellipsoid(centre: np.ndarray, axis: np.ndarray, half_length: float, width: float, depth: float,
               side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and normals (V, 3) of an ellipsoid: semi-axes half_length along `axis`, width
    along `side` (made perpendicular to axis), depth along the third direction."""
    z = axis / np.linalg.norm(axis)
    x = side - np.dot(side, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 0.0, 1.0] if abs(z[2]) < 0.9 else [1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    radii = np.array([width, depth, half_length])
    basis = np.stack([x, y, z])  # rows: local axes in world
    verts = (_SPHERE * radii) @ basis + centre
    normals = (_SPHERE / radii) @ basis
    return verts, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def _pieces(rig: Rig, body: Body | None) -> list[tuple[int, np.ndarray, np.ndarray, float, float, float]]:
    """(joint, start, end, width, depth, extra length) of every ellipsoid, metres."""
    positions, _ = rig.rest_pose()
    sk = rig.skeleton
    size = np.clip(body.leg_length(positions) / REFERENCE_LEG_M, 0.5, 2.0) if body is not None else 1.0
    torso = set(body.spine) | {body.hips} if body is not None else set()
    radius: dict[int, tuple[float, float]] = {}
    tips: dict[int, tuple[float, float, float]] = {}  # joint without children: (length, width, depth)
    if body is not None:
        for j in body.neck:
            radius[j] = (0.05, 0.05)
        for arm in body.arms:
            if arm.root is not None:
                radius[arm.root] = (0.055, 0.05)
            radius[arm.upper], radius[arm.lower] = (0.05, 0.05), (0.04, 0.04)
            tips[arm.end] = (0.09, 0.045, 0.022)
        for leg in body.legs:
            radius[leg.upper], radius[leg.lower], radius[leg.end] = (0.075, 0.075), (0.055, 0.055), (0.045, 0.04)
            if leg.tip is not None:
                tips[leg.tip] = (0.05, 0.04, 0.025)
        if body.head is not None:
            tips[body.head] = (0.2, 0.09, 0.1)
    children: dict[int, list[int]] = {}
    for j, p in enumerate(sk.parents):
        if p >= 0:
            children.setdefault(p, []).append(j)
    out = []
    for j in range(sk.njoints):
        for c in children.get(j, []):
            length = float(np.linalg.norm(positions[c] - positions[j]))
            if length < 0.01:
                continue
            if j in torso:
                lateral = abs(float(positions[c, 0] - positions[j, 0])) > 0.5 * length  # hips -> thigh tops
                w, d = (0.07, 0.07) if lateral else (0.15, 0.11)
            else:
                w, d = radius.get(j, (min(0.06, 0.25 * length), min(0.06, 0.25 * length)))
            out.append((j, positions[j], positions[c], w * size, d * size, 0.3 * min(w, d) * size))
        if not children.get(j) and sk.parents[j] >= 0:
            p = sk.parents[j]
            along = positions[j] - positions[p]
            if np.linalg.norm(along) < 1e-6:
                continue
            along = along / np.linalg.norm(along)
            length, w, d = tips.get(j, (0.06, 0.03, 0.03))
            out.append((j, positions[j], positions[j] + along * length * size, w * size, d * size, 0.0))
    return out


def body_mesh(rig: Rig, body: Body | None = None) -> BodyMesh:
    """The body of a rig in its rest pose (roles found from the names when `body` is None)."""
    if body is None:
        try:
            body = find_body(rig.skeleton)
        except RetargetError:
            body = None
    verts: list[np.ndarray] = []
    normals: list[np.ndarray] = []
    joints: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    side = np.array([1.0, 0.0, 0.0])
    for joint, start, end, width, depth, extra in _pieces(rig, body):
        axis = end - start
        half = 0.5 * float(np.linalg.norm(axis)) + extra
        v, n = _ellipsoid(0.5 * (start + end), axis, half, width, depth, side)
        faces.append(_TRIS + sum(len(x) for x in verts))
        verts.append(v)
        normals.append(n)
        joints.append(np.full(len(v), joint))
    nverts = sum(len(v) for v in verts)
    if nverts >= 2**16:
        raise ValueError(f"the body would have {nverts} vertices; at most 65535 fit the joint and index types")
    joint_idx = np.zeros((nverts, 4), dtype=np.uint16)
    joint_idx[:, 0] = np.concatenate(joints)
    weights = np.zeros((nverts, 4), dtype=np.float32)
    weights[:, 0] = 1.0
    return BodyMesh(
        positions=np.concatenate(verts).astype(np.float32),
        normals=np.concatenate(normals).astype(np.float32),
        joints=joint_idx,
        weights=weights,
        indices=np.concatenate(faces).reshape(-1).astype(np.uint32),
    )
