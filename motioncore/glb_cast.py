"""GLB for a story with several characters: one file, a skeleton and a body per character.

The layout of motioncore.glb repeated per character: each character's joint nodes (named
`<character>_<joint>`), its skin over them and a body node (the one body mesh, shared) at the
scene's root; one LINEAR animation with every character's root translation and joint
rotations (a character's keys end with its motion; glTF holds the last key after it, as the
player does). Conventions as motioncore.glb: metres, Y up; quaternions stored (x, y, z, w).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pygltflib as gl

from motioncore.body_mesh import BodyMesh
from motioncore.glb import (
    _inverse_bind_matrices,
    _xyzw,
    add_body_mesh,
    add_track_animation,
    child_lists,
    glb_bytes,
    new_gltf,
)
from motioncore.rig import Rig

# (name, rotations (T, J, 4) local (w, x, y, z), root positions (T, 3) metres)
Track = tuple[str, np.ndarray, np.ndarray]


def cast_to_glb(
    rig: Rig,
    tracks: Sequence[Track],
    fps: float,
    *,
    mesh: BodyMesh | None = None,
    copyright: str | None = None,
    extras: dict | None = None,
    name: str = "StoryMotion",
) -> bytes:
    """The GLB bytes of several characters of `rig`, each animated by its track, at fps."""
    sk = rig.skeleton
    if not tracks:
        raise ValueError("a cast GLB needs at least one character")
    gltf, buf = new_gltf(fps, copyright, extras)
    names = [t[0] for t in tracks]
    if len(set(names)) != len(names):
        raise ValueError(f"character names must be unique, got {names}")
    children = child_lists(sk.parents)
    rest = _xyzw(rig.rest_rotations)
    inverse_bind = _inverse_bind_matrices(rig)
    mesh_index = None if mesh is None else add_body_mesh(gltf, buf, mesh)
    scene_nodes: list[int] = []
    samplers: list[gl.AnimationSampler] = []
    channels: list[gl.AnimationChannel] = []
    for c, (who, rotations, root_positions) in enumerate(tracks):
        rotations = np.asarray(rotations, dtype=np.float64)
        root_positions = np.asarray(root_positions, dtype=np.float64)
        nframes = rotations.shape[0]
        if rotations.shape != (nframes, sk.njoints, 4) or root_positions.shape != (nframes, 3):
            raise ValueError(f"{who}: rotations must be (T, {sk.njoints}, 4) and root_positions (T, 3), "
                             f"got {rotations.shape}, {root_positions.shape}")
        base = len(gltf.nodes)
        for j in range(sk.njoints):
            translation = rig.rest_root if j == 0 else np.asarray(sk.offsets[j])
            if j == 0 and nframes:
                translation = root_positions[0]  # where the character stands before the animation plays
            kids = [base + k for k in children.get(j, [])]
            gltf.nodes.append(gl.Node(name=f"{who}_{sk.joint_names[j]}", translation=[float(v) for v in translation],
                                      rotation=[float(v) for v in rest[j]], children=kids or None))
        scene_nodes.append(base)
        if mesh_index is not None:
            gltf.skins.append(gl.Skin(name=who, joints=list(range(base, base + sk.njoints)), skeleton=base,
                                      inverseBindMatrices=buf.accessor(inverse_bind, gl.MAT4)))
            gltf.nodes.append(gl.Node(name=f"{who}_body", mesh=mesh_index, skin=c))
            scene_nodes.append(len(gltf.nodes) - 1)
        if nframes:
            add_track_animation(buf, samplers, channels, fps, rotations, root_positions, root_node=base)
    gltf.scenes.append(gl.Scene(name=name, nodes=scene_nodes))
    if samplers:
        gltf.animations.append(gl.Animation(name=name, samplers=samplers, channels=channels))
    return glb_bytes(gltf, buf)


__all__ = ["Track", "cast_to_glb"]
