"""GLB (glTF 2.0 binary): the whole animation as one file, once every frame is made.

A GLB states its buffer's length up front, so nothing leaves before the last frame (like BVH,
a prematched format: every pick is made first). The file (motioncore.glb) is a skinned
character (the body of motioncore.body_mesh on the output rig: the database skeleton in its
T-pose, or the request's rig in its rest pose) with one LINEAR animation: the root's
translation and every joint's rotation. `asset.copyright` carries the motion data's
attribution; `extras.storymotion` the plan as generated, the picks, the source clips with
their licences, the metrics and the timeline. A generation that fails part-way writes nothing
(the response ends empty; the CLI and jobs report the error).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np

from gateway.pipeline.orchestrator import Generation
from motioncore.body_mesh import BodyMesh, body_mesh
from motioncore.rig import Rig
from proto.v1.gateway import DoneMessage
from proto.v1.retrieval import Pick

_MESHES: dict[int, tuple[Rig, BodyMesh]] = {}  # id(rig) -> its body: rigs live as long as the gateway
_LOCK = threading.Lock()


def rig_body(rig: Rig) -> BodyMesh:
    """The body mesh of a rig, made once per rig object."""
    with _LOCK:
        hit = _MESHES.get(id(rig))
        if hit is not None and hit[0] is rig:
            return hit[1]
    mesh = body_mesh(rig)
    with _LOCK:
        if len(_MESHES) > 64:
            _MESHES.clear()
        _MESHES[id(rig)] = (rig, mesh)
    return mesh


def glb_extras(generation: Generation, picks: list[Pick], done: DoneMessage) -> dict:
    """`extras.storymotion` of the file: what the JSON result says besides the frames."""
    rt = generation.retargeter
    return {
        "storymotion": {
            "attribution": done.attribution,
            "plan": (done.plan or generation.plan).model_dump(mode="json"),
            "picks": [p.model_dump(mode="json") for p in picks],
            "sources": [s.model_dump(mode="json") for s in done.sources],
            "metrics": done.metrics.model_dump(mode="json"),
            "timeline": [t.model_dump(mode="json") for t in done.timeline],
            "synthesized_share": done.synthesized_share,
            "fps": generation.fps,
            "nframes": done.nframes or generation.nframes,
            "rig": None if rt is None else {"joints": rt.target.skeleton.njoints, "leg_scale": round(rt.scale, 4)},
        }
    }


def encode_glb(generation: Generation) -> Iterator[bytes]:
    from motioncore.glb import motion_to_glb  # pygltflib: not for every start that registers the format

    rig = generation.output_rig
    if rig is None:
        rig = Rig.identity_rest(generation.pipeline.db.skeleton)
    picks, chunks, done = generation.collect()
    if done is None:
        return
    njoints = rig.skeleton.njoints
    rotations = np.concatenate([c.rotations for c in chunks]) if chunks else np.zeros((0, njoints, 4))
    root = np.concatenate([c.root_positions for c in chunks]) if chunks else np.zeros((0, 3))
    yield motion_to_glb(rig, rotations, root, generation.fps, mesh=rig_body(rig), copyright=done.attribution,
                        extras=glb_extras(generation, picks, done))
