"""glTF 2.0 binary (GLB) for motions: write a skinned, animated character; read a rig back.

Written with pygltflib (the glTF object model and the GLB container; we only lay out the
binary buffer). The file holds:
- one node per joint, named as the joint, translation = its rest offset (the root's = the rest
  root position), rotation = its rest rotation; the joints' tree hangs from the root joint;
- a skin over those joints (the root joint its skeleton) with inverse bind matrices of the rest
  pose, and a node with the body mesh (motioncore.body_mesh) that the skin deforms, at the
  scene's root without a transform (as the spec asks of skinned meshes);
- one animation, LINEAR: the root joint's translation and every joint's rotation, one key per
  frame at t = k / fps seconds;
- `asset.copyright` (the motion data's attribution) and `extras` (what the caller gives: the
  plan, the sources, ...).
glTF is metres, Y up, right-handed, +Z forward, as motioncore; its quaternions are (x, y, z, w),
ours (w, x, y, z); matrices are column-major.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import pygltflib as gl

from motioncore import CANONICAL_FPS, budget
from motioncore.body_mesh import BodyMesh
from motioncore.rig import Rig
from motioncore.rotations import quat_normalize, quat_to_matrix
from motioncore.skeleton import Motion, Skeleton

GENERATOR = "StoryMotion"


class GlbError(ValueError):
    """A GLB that cannot be read as a rig or a motion."""


def continuous_quaternions(q: np.ndarray) -> np.ndarray:
    """q (T, ..., 4) with each frame's sign chosen nearest the previous frame's (same rotations;
    interpolating between keys then takes the short way)."""
    q = np.asarray(q, dtype=np.float64)
    if len(q) < 2:
        return q.copy()
    flips = np.sum(q[1:] * q[:-1], axis=-1) < 0  # (T-1, ...)
    sign = np.concatenate([np.ones((1,) + flips.shape[1:]), np.where(np.cumsum(flips, axis=0) % 2 == 1, -1.0, 1.0)])
    return q * sign[..., None]


class _Gltf(gl.GLTF2):
    """pygltflib's GLTF2 with `extras` written as given: its JSON writer drops every empty list,
    empty string and null anywhere in the document (extras included), which would change the
    plan and the picks we store there; they are put into the JSON after it."""

    raw_extras: dict | None = None  # (a class attribute, not a dataclass field: to_json skips it)

    def gltf_to_json(self, separators=None, indent="  ") -> str:  # noqa: ANN001 - pygltflib's signature
        text = super().gltf_to_json(separators=separators, indent=indent)
        if not self.raw_extras:
            return text
        data = json.loads(text)
        data["extras"] = self.raw_extras
        return json.dumps(data, separators=separators or (",", ":"), allow_nan=False)


class _Buffer:
    """The binary chunk, built view by view (each 4-byte aligned)."""

    def __init__(self, gltf: gl.GLTF2) -> None:
        self.gltf = gltf
        self.parts: list[bytes] = []
        self.length = 0

    def view(self, data: np.ndarray, target: int | None = None) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        self.gltf.bufferViews.append(gl.BufferView(buffer=0, byteOffset=self.length, byteLength=len(raw),
                                                   target=target))
        pad = (-len(raw)) % 4
        self.parts.append(raw + b"\0" * pad)
        self.length += len(raw) + pad
        return len(self.gltf.bufferViews) - 1

    def accessor(self, data: np.ndarray, kind: str, target: int | None = None, bounds: bool = False,
                 normalized: bool = False) -> int:
        component = {np.dtype(np.float32): gl.FLOAT, np.dtype(np.uint16): gl.UNSIGNED_SHORT,
                     np.dtype(np.uint32): gl.UNSIGNED_INT, np.dtype(np.uint8): gl.UNSIGNED_BYTE}[data.dtype]
        flat = data.reshape(len(data), -1)
        extra = {}
        if bounds:
            extra = {"min": flat.min(axis=0).tolist(), "max": flat.max(axis=0).tolist()}
        self.gltf.accessors.append(gl.Accessor(bufferView=self.view(data, target), componentType=component,
                                               count=len(data), type=kind, normalized=normalized or None, **extra))
        return len(self.gltf.accessors) - 1

    def blob(self) -> bytes:
        return b"".join(self.parts)


def _inverse_bind_matrices(rig: Rig) -> np.ndarray:
    """(J, 4, 4) float32, column-major per matrix, of the inverse rest world transforms."""
    positions, glob = rig.rest_pose()
    rot = quat_to_matrix(glob)  # (J, 3, 3) world from joint
    inv = np.zeros((rig.skeleton.njoints, 4, 4))
    inv[:, :3, :3] = np.swapaxes(rot, -1, -2)
    inv[:, :3, 3] = -np.einsum("jab,jb->ja", inv[:, :3, :3], positions)
    inv[:, 3, 3] = 1.0
    out = np.swapaxes(inv, -1, -2).astype(np.float32)  # column-major storage
    out[:, :3, 3] = 0.0  # the last row exactly (0, 0, 0, 1), as the validator checks
    out[:, 3, 3] = 1.0
    return out


def _xyzw(q: np.ndarray) -> np.ndarray:
    q = quat_normalize(np.asarray(q, dtype=np.float64))
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def motion_to_glb(
    rig: Rig,
    rotations: np.ndarray,
    root_positions: np.ndarray,
    fps: float,
    *,
    mesh: BodyMesh | None = None,
    copyright: str | None = None,
    extras: dict | None = None,
    name: str = "StoryMotion",
) -> bytes:
    """The GLB bytes of a motion of `rig`: rotations (T, J, 4) local, root_positions (T, 3)
    metres, at fps; with the body mesh (skinned) when given; T may be 0 (no animation)."""
    sk = rig.skeleton
    rotations = np.asarray(rotations, dtype=np.float64)
    root_positions = np.asarray(root_positions, dtype=np.float64)
    nframes = rotations.shape[0]
    if rotations.shape != (nframes, sk.njoints, 4) or root_positions.shape != (nframes, 3):
        raise ValueError(f"rotations must be (T, {sk.njoints}, 4) and root_positions (T, 3), "
                         f"got {rotations.shape}, {root_positions.shape}")
    gltf, buf = new_gltf(fps, copyright, extras)
    children = child_lists(sk.parents)
    rest = _xyzw(rig.rest_rotations)
    for j in range(sk.njoints):
        translation = rig.rest_root if j == 0 else np.asarray(sk.offsets[j])
        gltf.nodes.append(gl.Node(name=sk.joint_names[j], translation=[float(v) for v in translation],
                                  rotation=[float(v) for v in rest[j]], children=children.get(j) or None))
    scene_nodes = [0]
    if mesh is not None:
        add_body_mesh(gltf, buf, mesh)
        gltf.skins.append(gl.Skin(name=name, joints=list(range(sk.njoints)), skeleton=0,
                                  inverseBindMatrices=buf.accessor(_inverse_bind_matrices(rig), gl.MAT4)))
        gltf.nodes.append(gl.Node(name="body", mesh=0, skin=0))
        scene_nodes.append(len(gltf.nodes) - 1)
    gltf.scenes.append(gl.Scene(name=name, nodes=scene_nodes))
    if nframes:
        samplers: list[gl.AnimationSampler] = []
        channels: list[gl.AnimationChannel] = []
        add_track_animation(buf, samplers, channels, fps, rotations, root_positions, root_node=0)
        gltf.animations.append(gl.Animation(name=name, samplers=samplers, channels=channels))
    return glb_bytes(gltf, buf)


def new_gltf(fps: float, copyright: str | None, extras: dict | None) -> tuple[_Gltf, _Buffer]:
    """An empty glTF document of ours (asset, scene 0, extras) and its binary buffer, for an
    animation at fps (checked positive)."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    gltf = _Gltf(asset=gl.Asset(version="2.0", generator=GENERATOR, copyright=copyright or None), scene=0)
    gltf.raw_extras = extras or None
    return gltf, _Buffer(gltf)


def glb_bytes(gltf: _Gltf, buf: _Buffer) -> bytes:
    """The GLB file of a document and its buffer."""
    blob = buf.blob()
    gltf.buffers.append(gl.Buffer(byteLength=len(blob)))
    gltf.set_binary_blob(blob)
    return b"".join(gltf.save_to_bytes())


def child_lists(parents: Sequence[int] | np.ndarray) -> dict[int, list[int]]:
    """Joint index -> its children's indices, in joint order (glTF's `children`)."""
    children: dict[int, list[int]] = {}
    for j, p in enumerate(parents):
        if p >= 0:
            children.setdefault(int(p), []).append(j)
    return children


def add_body_mesh(gltf: gl.GLTF2, buf: _Buffer, mesh: BodyMesh) -> int:
    """Append the skinned body's accessors, its material and mesh; returns the mesh's index."""
    attributes = gl.Attributes(
        POSITION=buf.accessor(mesh.positions, gl.VEC3, gl.ARRAY_BUFFER, bounds=True),
        NORMAL=buf.accessor(mesh.normals, gl.VEC3, gl.ARRAY_BUFFER),
        JOINTS_0=buf.accessor(mesh.joints, gl.VEC4, gl.ARRAY_BUFFER),
        WEIGHTS_0=buf.accessor(mesh.weights, gl.VEC4, gl.ARRAY_BUFFER),
    )
    indices = buf.accessor(mesh.indices, gl.SCALAR, gl.ELEMENT_ARRAY_BUFFER)
    gltf.materials.append(gl.Material(name="body", pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorFactor=[0.78, 0.80, 0.86, 1.0], metallicFactor=0.0, roughnessFactor=0.7)))
    gltf.meshes.append(gl.Mesh(name="body", primitives=[gl.Primitive(attributes=attributes, indices=indices,
                                                                       material=len(gltf.materials) - 1)]))
    return len(gltf.meshes) - 1


def add_track_animation(buf: _Buffer, samplers: list[gl.AnimationSampler], channels: list[gl.AnimationChannel],
                        fps: float, rotations: np.ndarray, root_positions: np.ndarray, root_node: int) -> None:
    """Append one skeleton's samplers and channels: root translation, then each joint's rotation.

    rotations: (T, J, 4) wxyz; root_positions: (T, 3); joint j is node root_node + j."""
    times = (np.arange(rotations.shape[0]) / float(fps)).astype(np.float32)
    time_acc = buf.accessor(times, gl.SCALAR, bounds=True)
    samplers.append(gl.AnimationSampler(input=time_acc, output=buf.accessor(root_positions.astype(np.float32), gl.VEC3),
                                        interpolation=gl.ANIM_LINEAR))
    channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                        target=gl.AnimationChannelTarget(node=root_node, path="translation")))
    quats = _xyzw(continuous_quaternions(rotations)).astype(np.float32)
    for j in range(rotations.shape[1]):
        samplers.append(gl.AnimationSampler(input=time_acc, output=buf.accessor(quats[:, j], gl.VEC4),
                                            interpolation=gl.ANIM_LINEAR))
        channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                            target=gl.AnimationChannelTarget(node=root_node + j, path="rotation")))


# ------------------------------------------------------------------------------------ reading


def _node_matrix(node: gl.Node) -> np.ndarray:
    if node.matrix:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    r = node.rotation or [0.0, 0.0, 0.0, 1.0]
    m[:3, :3] = quat_to_matrix(np.array([r[3], r[0], r[1], r[2]], dtype=np.float64))
    m[:3, :3] *= np.asarray(node.scale or [1.0, 1.0, 1.0], dtype=np.float64)[None, :]
    m[:3, 3] = node.translation or [0.0, 0.0, 0.0]
    return m


def _decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(translation (3,), rotation (4,) wxyz, uniform scale) of an affine matrix (4, 4)."""
    from motioncore.rotations import matrix_to_quat

    linear = m[:3, :3]
    scale = float(np.cbrt(abs(np.linalg.det(linear))))
    if scale < 1e-12:
        raise GlbError("a joint node has a zero scale")
    return m[:3, 3].copy(), matrix_to_quat(linear / scale), scale


# Caps on what a GLB from outside may hold, checked on its JSON chunk before pygltflib parses
# it: pygltflib builds an object per JSON object at 0.15-0.45 ms each, and its parse cannot be
# stopped by the request's deadline (20,000 empty accessors, an 80 KB file, took 8.7 s). Real
# rigs have tens to a few hundred joints, a depth under 40 and a few mesh nodes; only what the
# readers use reaches pygltflib (GLB_READ_KEYS, NODE_KEYS), so meshes, materials, textures and
# extras cost nothing however many there are.
MAX_GLB_NODES = 1024
MAX_GLB_JOINTS = 512
MAX_GLB_DEPTH = 128
MAX_NAME_CHARS = 128
MAX_GLB_OBJECTS = 2048  # JSON objects handed to pygltflib (nodes, skin, animation, accessors, views...)
MAX_GLB_ACCESSORS = 1024
MAX_GLB_BUFFER_VIEWS = 1024
RIG_KEYS = ("asset", "nodes", "skins")  # what rig_from_glb reads
MOTION_KEYS = (*RIG_KEYS, "animations", "accessors", "bufferViews", "buffers")  # and glb_motion
NODE_KEYS = ("name", "children", "mesh", "camera", "skin", "matrix", "translation", "rotation", "scale")


def _count_objects(value: object, limit: int) -> int:
    """JSON objects (dicts) in `value`, counted without recursion; stops past `limit`."""
    count, stack = 0, [value]
    while stack and count <= limit:
        v = stack.pop()
        if isinstance(v, dict):
            count += 1
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(x for x in v if isinstance(x, dict | list))
    return count


def _capped(n: int, limit: int, what: str) -> None:
    if n > limit:
        raise GlbError(f"the GLB has {n} {what}; the limit is {limit}")


def _reduced(data: bytes, keys: tuple[str, ...]) -> bytes:
    """The GLB with only what the reader uses in its JSON chunk (`keys`; a node's NODE_KEYS; the
    first skin and animation), its caps checked first: the node and joint counts, accessors,
    buffer views and every JSON object left. A file whose container or JSON is malformed is
    returned as it is, for pygltflib's own error."""
    import struct

    if len(data) < 20:
        return data
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON":
        return data
    try:
        doc = json.loads(data[20:20 + length])
    except (ValueError, UnicodeDecodeError):
        return data
    except RecursionError:
        raise GlbError("the GLB's JSON is nested too deeply") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("nodes"), list):
        return data
    nodes = doc["nodes"]
    _capped(len(nodes), MAX_GLB_NODES, "nodes")
    skins = doc.get("skins")
    if isinstance(skins, list) and skins and isinstance(skins[0], dict):
        joints = skins[0].get("joints")
        count = len(joints) if isinstance(joints, list) else 0
    else:
        count = sum(1 for n in nodes if isinstance(n, dict) and n.get("mesh") is None and n.get("camera") is None)
    if count > MAX_GLB_JOINTS:
        raise GlbError(f"the GLB's skeleton has {count} joints; the limit is {MAX_GLB_JOINTS}")
    for key, limit, what in (("accessors", MAX_GLB_ACCESSORS, "accessors"),
                             ("bufferViews", MAX_GLB_BUFFER_VIEWS, "buffer views")):
        if key in keys and isinstance(doc.get(key), list):
            _capped(len(doc[key]), limit, what)
    out = {k: doc[k] for k in keys if k in doc}
    out["nodes"] = [{k: n[k] for k in NODE_KEYS if k in n} if isinstance(n, dict) else n for n in nodes]
    for k in ("skins", "animations"):  # the readers use the first of each
        if isinstance(out.get(k), list):
            out[k] = out[k][:1]
    _capped(_count_objects(out, MAX_GLB_OBJECTS), MAX_GLB_OBJECTS, "JSON objects in what is read")
    text = json.dumps(out).encode()
    text += b" " * (-len(text) % 4)
    rest = data[20 + length:]  # the BIN chunk, as it came
    return b"glTF" + struct.pack("<II", 2, 20 + len(text) + len(rest)) + struct.pack("<I4s", len(text), b"JSON") \
        + text + rest


def _load(data: bytes, keys: tuple[str, ...] = MOTION_KEYS) -> gl.GLTF2:
    if data[:4] != b"glTF":
        raise GlbError("not a GLB file (no 'glTF' magic)")
    data = _reduced(data, keys)
    try:
        gltf = gl.GLTF2.load_from_bytes(data)
    except Exception as exc:  # pygltflib raises whatever its parser hits
        raise GlbError(f"cannot read the GLB: {type(exc).__name__}") from exc
    if not gltf.nodes:
        raise GlbError("the GLB has no nodes")
    if len(gltf.nodes) > MAX_GLB_NODES:
        raise GlbError(f"the GLB has {len(gltf.nodes)} nodes; the limit is {MAX_GLB_NODES}")
    return gltf


def _finite_numbers(values: object, count: int, what: str) -> None:
    if values is None:
        return
    if not isinstance(values, list | tuple) or len(values) != count:
        raise GlbError(f"{what} must be {count} numbers")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise GlbError(f"{what} must be finite numbers")


def _check_node(index: int, node: gl.Node) -> None:
    where = f"node {index}"
    _finite_numbers(node.translation, 3, f"{where} translation")
    _finite_numbers(node.rotation, 4, f"{where} rotation")
    _finite_numbers(node.scale, 3, f"{where} scale")
    _finite_numbers(node.matrix, 16, f"{where} matrix")
    if node.name is not None:
        if not isinstance(node.name, str):
            raise GlbError(f"{where} name must be a string")
        if len(node.name) > MAX_NAME_CHARS:
            raise GlbError(f"{where} name has {len(node.name)} characters; the limit is {MAX_NAME_CHARS}")
        if any(not ch.isprintable() or ch.isspace() for ch in node.name):
            raise GlbError(f"{where} name {node.name[:40]!r} holds a space or a control character")


def node_parents(gltf: gl.GLTF2) -> dict[int, int]:
    """child node -> parent node, with the node graph checked to be a forest (glTF's rule: each
    node the child of at most one node, no cycles) of depth <= MAX_GLB_DEPTH; GlbError else."""
    count = len(gltf.nodes)
    parent: dict[int, int] = {}
    for i, node in enumerate(gltf.nodes):
        children = node.children or []
        if not isinstance(children, list):
            raise GlbError(f"node {i} children must be a list")
        for c in children:
            if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < count:
                raise GlbError(f"node {i} lists a child {c!r} that is not a node index")
            if c == i:
                raise GlbError(f"node {i} lists itself as a child")
            if c in parent:
                raise GlbError(f"node {c} is the child of two nodes ({parent[c]} and {i})")
            parent[c] = i
    depth: dict[int, int] = {}
    for start in range(count):
        if start % 256 == 0:
            budget.check("reading the GLB's node tree")
        path: list[int] = []
        n: int | None = start
        while n is not None and n not in depth:
            path.append(n)
            if len(path) > count:  # a chain longer than the nodes there are: a cycle
                raise GlbError(f"the GLB's nodes form a cycle (through node {start})")
            n = parent.get(n)
        base = -1 if n is None else depth[n]
        for k, m in enumerate(reversed(path)):
            depth[m] = base + 1 + k
        if depth[start] > MAX_GLB_DEPTH:
            raise GlbError(f"the GLB's node tree is deeper than {MAX_GLB_DEPTH}")
    return parent


def _joint_nodes(gltf: gl.GLTF2, parent: dict[int, int]) -> list[int]:
    """Node indices of the skeleton, parents first: the first skin's joints, else the largest tree
    of nodes without a mesh. `parent` from node_parents (a checked forest)."""
    if gltf.skins:
        listed = gltf.skins[0].joints or []
        if not all(isinstance(j, int) and not isinstance(j, bool) and 0 <= j < len(gltf.nodes) for j in listed):
            raise GlbError("skin 0 lists a joint that is not a node index")
        joints = set(listed)
    else:
        joints = {i for i, n in enumerate(gltf.nodes) if n.mesh is None and n.camera is None}
    roots = [j for j in sorted(joints) if parent.get(j) not in joints]
    trees = []
    for r in roots:
        order, stack = [], [r]
        while stack:  # a checked forest: each node is reached once
            n = stack.pop()
            order.append(n)
            stack.extend(reversed([c for c in (gltf.nodes[n].children or []) if c in joints]))
        trees.append(order)
    if not trees:
        raise GlbError("the GLB has no joint nodes")
    best = max(trees, key=len)
    if len(best) > MAX_GLB_JOINTS:
        raise GlbError(f"the GLB's skeleton has {len(best)} joints; the limit is {MAX_GLB_JOINTS}")
    return best


def rig_from_glb(data: bytes) -> Rig:
    """The rig of a GLB: its skeleton (the first skin's joints, or its node tree), the nodes' rest
    translations and rotations, metres. Transforms of the nodes above the skeleton (an armature
    node, a unit scale such as Mixamo's 0.01) are folded into the root joint and the offsets."""
    return _rig(_load(data, RIG_KEYS))


def _rig(gltf: gl.GLTF2) -> Rig:
    parent = node_parents(gltf)
    order = _joint_nodes(gltf, parent)
    slot = {n: k for k, n in enumerate(order)}
    above = np.eye(4)
    p = parent.get(order[0])
    while p is not None:
        _check_node(p, gltf.nodes[p])
        above = _node_matrix(gltf.nodes[p]) @ above
        p = parent.get(p)
    names: list[str] = []
    parents: list[int] = []
    offsets: list[np.ndarray] = []
    rests: list[np.ndarray] = []
    scale_of: dict[int, float] = {}
    for n in order:
        node = gltf.nodes[n]
        _check_node(n, node)
        pn = parent.get(n)
        local = _node_matrix(node)
        if n == order[0]:
            t, q, s = _decompose(above @ local)
            outer, parent_slot = 1.0, -1
        else:
            if pn is None:  # the order walks down from the root: every other joint has a parent
                raise GlbError(f"joint node {n} has no parent in the skin")
            t, q, s = _decompose(local)
            outer, parent_slot = scale_of[pn], slot[pn]
            t = t * outer
        scale_of[n] = outer * s
        names.append(node.name or f"joint{len(names)}")
        parents.append(parent_slot)
        offsets.append(t)
        rests.append(q)
    if len(set(names)) != len(names):
        raise GlbError("joint names in the GLB are not unique")
    root = np.asarray(offsets[0], dtype=np.float64)
    if not (np.all(np.isfinite(root)) and all(np.all(np.isfinite(o)) for o in offsets)):
        raise GlbError("the GLB's joint transforms are not finite")
    offsets[0] = np.zeros(3)
    skeleton = Skeleton(tuple(names), tuple(parents), np.asarray(offsets, dtype=np.float64))
    return Rig(skeleton, quat_normalize(np.asarray(rests)), root)


def glb_motion(data: bytes) -> tuple[Rig, Motion]:
    """A GLB's rig and its first animation as a Motion (rotations of the nodes' rotation channels,
    the root joint's translation channel; keys at a constant rate, as we write them)."""
    gltf = _load(data)
    rig = _rig(gltf)
    if not gltf.animations:
        raise GlbError("the GLB has no animation")
    order = _joint_nodes(gltf, node_parents(gltf))
    slot = {n: k for k, n in enumerate(order)}
    blob = gltf.binary_blob() or b""

    def read(index: object) -> np.ndarray:
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(gltf.accessors):
            raise GlbError(f"an animation sampler names accessor {index!r}, which is not there")
        acc = gltf.accessors[index]
        width = {gl.SCALAR: 1, gl.VEC3: 3, gl.VEC4: 4}.get(acc.type)
        if width is None or acc.componentType != gl.FLOAT or acc.bufferView is None \
                or not 0 <= acc.bufferView < len(gltf.bufferViews):
            raise GlbError(f"accessor {index} is not float SCALAR/VEC3/VEC4 data in a buffer view")
        view = gltf.bufferViews[acc.bufferView]
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        size = int(acc.count or 0) * width * 4
        if acc.count is None or acc.count < 0 or start < 0 or start + size > len(blob) \
                or (acc.byteOffset or 0) + size > (view.byteLength or 0):
            raise GlbError(f"accessor {index} reaches past its buffer")
        values = np.frombuffer(blob, dtype=np.float32, count=acc.count * width, offset=start)
        if not np.all(np.isfinite(values)):
            raise GlbError(f"accessor {index} holds a value that is not finite")
        return values.reshape(acc.count, width)

    anim = gltf.animations[0]
    if not anim.samplers:
        raise GlbError("the GLB's animation has no samplers")
    times = read(anim.samplers[0].input)[:, 0]
    nframes = len(times)
    if nframes > 1 and not times[-1] > times[0]:
        raise GlbError("the animation's key times do not increase")
    fps = float((nframes - 1) / (times[-1] - times[0])) if nframes > 1 else CANONICAL_FPS
    rotations = np.tile(rig.rest_rotations, (nframes, 1, 1))
    root = np.tile(rig.rest_root, (nframes, 1))
    for channel in anim.channels:
        j = slot.get(channel.target.node) if channel.target is not None else None
        if j is None:
            continue
        if not isinstance(channel.sampler, int) or not 0 <= channel.sampler < len(anim.samplers):
            raise GlbError(f"an animation channel names sampler {channel.sampler!r}, which is not there")
        values = read(anim.samplers[channel.sampler].output).astype(np.float64)
        if len(values) != nframes:
            raise GlbError("an animation channel has another number of keys than the first sampler")
        if channel.target.path == "rotation":
            rotations[:, j] = values[:, [3, 0, 1, 2]]
        elif channel.target.path == "translation" and j == 0:
            root = values
    return rig, Motion(rig.skeleton, quat_normalize(rotations), root, fps=fps)
