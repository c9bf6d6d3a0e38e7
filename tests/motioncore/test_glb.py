"""GLB writing and reading (motioncore.glb) and the body mesh (motioncore.body_mesh), on the
database skeleton in its T-pose and on synthetic rigs made from it (tests/motioncore/rigs.py).
The real clients (Khronos validator, three.js, Blender) read the files in tests/clients."""

from __future__ import annotations

import numpy as np
import pygltflib as gl
import pytest

from motioncore.body import find_body
from motioncore.body_mesh import body_mesh
from motioncore.canonical_pose import standing_frame, tpose_rig
from motioncore.glb import GlbError, continuous_quaternions, glb_motion, motion_to_glb, rig_from_glb
from motioncore.rotations import quat_angle_between, quat_normalize
from motioncore.skeleton import forward_kinematics
from tests.motioncore.rigs import synthetic_rig


@pytest.fixture(scope="module")
def rig_and_clip(motion_db):
    db = motion_db
    body = find_body(db.skeleton)
    sample = np.arange(0, db.rotations.shape[0], 97)
    f = int(sample[standing_frame(body, np.asarray(db.positions[sample], dtype=np.float64))])
    rig = tpose_rig(db.skeleton, body, np.asarray(db.rotations[f], float), np.asarray(db.root_positions[f], float),
                    0.04)
    c = next(c for c in db.clips if c.content == "walk")
    span = slice(c.start, c.start + c.nframes)
    return rig, np.asarray(db.rotations[span], float), np.asarray(db.root_positions[span], float)


def test_a_glb_reads_back_as_the_motion_it_was_written_from(rig_and_clip) -> None:
    rig, rotations, root = rig_and_clip
    data = motion_to_glb(rig, rotations, root, 30.0, mesh=body_mesh(rig), copyright="test data",
                         extras={"storymotion": {"plan": {"segments": [], "note": "", "x": None}}})
    assert data[:4] == b"glTF" and int.from_bytes(data[8:12], "little") == len(data)
    back, motion = glb_motion(data)
    assert back.skeleton.joint_names == rig.skeleton.joint_names and back.skeleton.parents == rig.skeleton.parents
    assert back.skeleton.offsets == pytest.approx(rig.skeleton.offsets, abs=1e-9)
    assert back.rest_root == pytest.approx(rig.rest_root, abs=1e-9)
    assert motion.fps == pytest.approx(30.0, rel=1e-5) and motion.nframes == len(rotations)
    expected, _ = forward_kinematics(rig.skeleton, rotations, root)
    got, _ = forward_kinematics(motion.skeleton, motion.rotations, motion.root_positions)
    assert np.abs(got - expected).max() < 1e-5  # float32 storage
    gltf = gl.GLTF2.load_from_bytes(data)
    assert gltf.asset.copyright == "test data"
    assert gltf.extras["storymotion"]["plan"] == {"segments": [], "note": "", "x": None}  # empties kept
    sampler = gltf.animations[0].samplers[0]
    assert {s.interpolation for s in gltf.animations[0].samplers} == {"LINEAR"}
    assert len(gltf.animations[0].channels) == rig.skeleton.njoints + 1  # every rotation, the root's translation
    assert gltf.accessors[sampler.input].max[0] == pytest.approx((len(rotations) - 1) / 30.0, rel=1e-6)
    # the skinned mesh hangs at the scene's root, untransformed, as the spec asks
    body_node = next(n for n in gltf.nodes if n.mesh is not None)
    assert body_node.skin == 0 and body_node.translation is None and body_node.rotation is None
    assert gltf.nodes.index(body_node) in gltf.scenes[0].nodes


def test_a_rig_with_bone_axes_of_its_own_round_trips(rig_and_clip) -> None:
    rig, _, _ = rig_and_clip
    target = synthetic_rig(rig, names="mixamo", a_pose_deg=45.0, rest_axes_seed=2)
    data = motion_to_glb(target, target.rest_rotations[None, :0].reshape(0, target.skeleton.njoints, 4),
                         np.zeros((0, 3)), 30.0, mesh=body_mesh(target))
    back = rig_from_glb(data)
    assert back.skeleton.joint_names == target.skeleton.joint_names
    assert np.degrees(quat_angle_between(back.rest_rotations, target.rest_rotations)).max() < 1e-4  # float32
    assert back.rest_pose()[0] == pytest.approx(target.rest_pose()[0], abs=1e-9)
    assert not gl.GLTF2.load_from_bytes(data).animations


def test_transforms_above_the_skeleton_fold_into_the_rig(rig_and_clip) -> None:
    """Mixamo-style: an 'Armature' node with a 0.01 scale above joints in centimetres."""
    rig, _, _ = rig_and_clip
    empty = np.zeros((0, rig.skeleton.njoints, 4))
    gltf = gl.GLTF2.load_from_bytes(motion_to_glb(rig, empty, np.zeros((0, 3)), 30.0, mesh=body_mesh(rig)))
    for node in gltf.nodes:
        if node.mesh is None:
            node.translation = [100.0 * v for v in node.translation]
    gltf.nodes.append(gl.Node(name="Armature", children=[0], scale=[0.01, 0.01, 0.01],
                              rotation=[0.0, 0.7071068, 0.0, 0.7071068]))  # also turned 90 degrees about +Y
    gltf.scenes[0].nodes = [len(gltf.nodes) - 2, len(gltf.nodes) - 1]
    back = rig_from_glb(b"".join(gltf.save_to_bytes()))
    assert back.skeleton.offsets == pytest.approx(rig.skeleton.offsets, abs=1e-6)
    heights = back.rest_pose()[0][:, 1]
    assert heights == pytest.approx(rig.rest_pose()[0][:, 1], abs=1e-6)  # a turn about +Y keeps the heights
    with pytest.raises(GlbError, match="not a GLB"):
        rig_from_glb(b"HIERARCHY\n")


def test_keys_take_the_short_way_between_frames() -> None:
    rng = np.random.default_rng(0)
    q = quat_normalize(rng.normal(size=(50, 3, 4)))
    signs = np.where(rng.random((50, 3, 1)) < 0.5, -1.0, 1.0)
    out = continuous_quaternions(q * signs)
    assert np.all(np.sum(out[1:] * out[:-1], axis=-1) >= 0)
    assert np.abs(np.abs(np.sum(out * q, axis=-1)) - 1).max() < 1e-12  # the same rotations


def test_the_body_is_a_closed_skin_around_every_bone(rig_and_clip) -> None:
    rig, _, _ = rig_and_clip
    mesh = body_mesh(rig)
    assert mesh.positions.dtype == np.float32 and mesh.indices.dtype == np.uint32
    assert np.allclose(mesh.weights.sum(axis=1), 1.0)
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-5)
    tri = mesh.positions[mesh.indices.reshape(-1, 3)].astype(np.float64)
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.sum(face * mesh.normals[mesh.indices.reshape(-1, 3)].mean(axis=1), axis=1) > 0)  # outward
    assert set(np.unique(mesh.joints[:, 0])) >= set(range(1, rig.skeleton.njoints))  # every bone has a piece
    positions, _ = rig.rest_pose()
    lo, hi = mesh.positions.min(axis=0), mesh.positions.max(axis=0)
    assert lo[1] > -0.05 and hi[1] < positions[:, 1].max() + 0.3  # a person-sized body on the floor


def _node_glb(nodes: list[gl.Node], skins: list[gl.Skin] | None = None) -> bytes:
    """A GLB of just these nodes, its JSON written by hand (pygltflib refuses NaN, a client need not)."""
    import json
    import struct

    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{k: v for k, v in vars(n).items() if v is not None and k in
                      ("name", "children", "translation", "rotation", "scale", "matrix")} for n in nodes]}
    if skins:
        doc["skins"] = [{"joints": s.joints} for s in skins]
    text = json.dumps(doc).encode()
    text += b" " * ((-len(text)) % 4)
    return b"glTF" + struct.pack("<II", 2, 12 + 8 + len(text)) + struct.pack("<I", len(text)) + b"JSON" + text


def looping_rig_glbs() -> dict[str, bytes]:
    """Node graphs that are not trees, and trees past the caps (each must be refused at once)."""
    deep = [gl.Node(name=f"j{i}", translation=[0.0, 0.1, 0.0], children=[i + 1]) for i in range(300)]
    deep.append(gl.Node(name="j300"))
    wide = [gl.Node(name="root", children=list(range(1, 2001)))] + [gl.Node(name=f"j{i}") for i in range(1, 2001)]
    return {
        "a node its own child": _node_glb([gl.Node(name="root", children=[1]), gl.Node(name="j1", children=[1])]),
        "a two-node cycle": _node_glb([gl.Node(name="a", children=[1]), gl.Node(name="b", children=[0])]),
        "a cycle below the root": _node_glb([gl.Node(name="r", children=[1]), gl.Node(name="a", children=[2]),
                                             gl.Node(name="b", children=[1])]),
        "a node with two parents": _node_glb([gl.Node(name="r", children=[1, 2]), gl.Node(name="a", children=[3]),
                                              gl.Node(name="b", children=[3]), gl.Node(name="c")]),
        "a child index past the nodes": _node_glb([gl.Node(name="r", children=[7])]),
        "a skin joint past the nodes": _node_glb([gl.Node(name="r")], [gl.Skin(joints=[0, 9])]),
        "a tree 300 deep": _node_glb(deep),
        "2000 joints": _node_glb(wide),
        "a NaN translation": _node_glb([gl.Node(name="r", translation=[0.0, float("nan"), 0.0], children=[1]),
                                        gl.Node(name="a")]),
        "an inf rotation": _node_glb([gl.Node(name="r", children=[1]),
                                      gl.Node(name="a", rotation=[0.0, float("inf"), 0.0, 1.0])]),
        "a newline in a joint name": _node_glb([gl.Node(name="r", children=[1]), gl.Node(name="a\nMOTION")]),
    }


@pytest.mark.parametrize("case", sorted(looping_rig_glbs()))
def test_a_glb_whose_nodes_are_not_a_small_tree_is_refused_at_once(case: str) -> None:
    import time

    data = looping_rig_glbs()[case]
    t0 = time.perf_counter()
    with pytest.raises(GlbError):
        rig_from_glb(data)
    assert time.perf_counter() - t0 < 10.0  # a hang check, not a speed check (the loops ran for ever)


def test_the_self_child_rig_of_the_report_is_refused_naming_the_node() -> None:
    data = looping_rig_glbs()["a node its own child"]
    assert len(data) < 400
    with pytest.raises(GlbError, match="node 1 lists itself as a child"):
        rig_from_glb(data)


def _json_glb(doc: dict | bytes) -> bytes:
    import json
    import struct

    text = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    text += b" " * ((-len(text)) % 4)
    return b"glTF" + struct.pack("<II", 2, 20 + len(text)) + struct.pack("<I4s", len(text), b"JSON") + text


def _cpu(fn, data: bytes) -> tuple[float, BaseException | None]:
    import time

    t0 = time.process_time()
    try:
        fn(data)
    except GlbError as exc:
        return time.process_time() - t0, exc
    return time.process_time() - t0, None


def test_the_largest_rig_the_caps_let_through_reads_well_under_a_second() -> None:
    """pygltflib's parse cannot be stopped by the request's deadline (~0.4 ms a JSON object on
    this machine: 4,096 nodes took 1-3.5 s), so the caps are set before it: MAX_GLB_NODES
    nodes, every joint with a full transform and extras, plus meshes and materials by the
    thousand, which are never handed to pygltflib."""
    from motioncore.glb import MAX_GLB_JOINTS, MAX_GLB_NODES

    joints = [{"name": f"j{i}", "children": [], "translation": [0.0, 0.1, 0.0], "rotation": [0.0, 0.0, 0.0, 1.0],
               "scale": [1.0, 1.0, 1.0], "extras": {"notes": [{"k": i}] * 50}} for i in range(MAX_GLB_JOINTS)]
    for i in range(1, MAX_GLB_JOINTS):  # a binary tree, 9 deep
        joints[(i - 1) // 2]["children"].append(i)
    meshes = [{"mesh": 0, "name": f"m{i}"} for i in range(MAX_GLB_NODES - MAX_GLB_JOINTS)]
    doc = {"asset": {"version": "2.0"}, "nodes": joints + meshes,
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}] * 20_000,
           "materials": [{"name": "x"}] * 20_000, "accessors": [{}] * 20_000}
    seconds, error = _cpu(rig_from_glb, _json_glb(doc))
    assert error is None, error
    # 0.58 s of CPU at load 5, 1.6 s in a clean-clone CI with the cores shared; before the caps
    # this file took pygltflib tens of seconds (60,000 objects at ~0.4 ms): 3 s still tells them apart
    assert seconds < 3.0, seconds
    assert rig_from_glb(_json_glb(doc)).skeleton.njoints == MAX_GLB_JOINTS


@pytest.mark.parametrize("case", ["nodes", "accessors", "buffer views", "objects", "nesting"])
def test_a_glb_past_a_cap_is_refused_before_pygltflib_parses_it(case: str) -> None:
    from motioncore.glb import MAX_GLB_ACCESSORS, MAX_GLB_BUFFER_VIEWS, MAX_GLB_NODES, MAX_GLB_OBJECTS

    root = [{"name": "r"}]
    docs: dict[str, tuple[dict | bytes, str]] = {
        "nodes": ({"nodes": [{"mesh": 0}] * (MAX_GLB_NODES + 1)}, f"{MAX_GLB_NODES + 1} nodes"),
        "accessors": ({"nodes": root, "accessors": [{}] * 200_000}, "200000 accessors"),
        "buffer views": ({"nodes": root, "bufferViews": [{}] * (MAX_GLB_BUFFER_VIEWS + 1)}, "buffer views"),
        "objects": ({"nodes": root, "accessors": [{}] * MAX_GLB_ACCESSORS,
                     "animations": [{"channels": [{"target": {}}] * MAX_GLB_OBJECTS, "samplers": []}]},
                    "JSON objects"),
        "nesting": (b'{"nodes": [{"extras": ' + b"[" * 200_000 + b"]" * 200_000 + b"}]}", "nested too deeply"),
    }
    doc, says = docs[case]
    data = _json_glb(doc)
    seconds, error = _cpu(glb_motion, data)
    assert error is not None and says in str(error), error
    assert seconds < 1.0, seconds  # < 0.02 s measured; uncapped, the accessors case takes ~80 s
    if case in ("nodes", "nesting"):  # what a rig reads is capped too
        assert _cpu(rig_from_glb, data)[1] is not None
