"""Real clients read the GLB the pipeline writes: the Khronos glTF-Validator, three.js
(GLTFLoader + AnimationMixer under node) and Blender's glTF importer (headless).

`storymotion generate` writes the golden story as BVH and GLB, once on the database skeleton
and once retargeted to a rig given as a GLB (made here from the database skeleton: Character
Creator names, 20 % longer legs, an A-pose rest, bone axes of its own). The validator finds no
error and no warning; three.js and Blender put every joint at frame 100 where our BVH does
(within 1e-3 m). Set-up: scripts/setup-clients.sh (Debian `blender` and python3-numpy; `npm ci`
here for three.js and gltf-validator).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motioncore.bvh import bvh_to_motion, read_bvh
from motioncore.skeleton import forward_kinematics
from tests.golden import golden

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
FRAME = 100
FPS = 30.0


def _sanitized(name: str) -> str:
    """three.js's PropertyBinding.sanitizeNodeName: spaces to '_', reserved characters dropped."""
    return "".join(c for c in name.replace(" ", "_") if c not in "[].:/")


@pytest.fixture(scope="module")
def outputs(motion_db, tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """kind -> (BVH, GLB) of the golden story: 'database' skeleton, and 'rig' (a GLB rig)."""
    from gateway.rigs import database_rig
    from gateway.settings import GatewaySettings
    from motioncore.body_mesh import body_mesh
    from motioncore.glb import motion_to_glb
    from motioncore.metrics import foot_rest_heights
    from tests.motioncore.rigs import synthetic_rig

    out = tmp_path_factory.mktemp("glb")
    feet = list(motion_db.body_parts.feet)
    rest = foot_rest_heights(np.asarray(motion_db.positions[::50][:, feet, 1]), np.asarray(motion_db.contacts[::50]))
    source = database_rig(motion_db.skeleton, motion_db.positions, motion_db.rotations, motion_db.root_positions, rest)
    rig = synthetic_rig(source, names="cc", leg_scale=1.2, a_pose_deg=45.0, rest_axes_seed=4)
    empty = np.zeros((0, rig.skeleton.njoints, 4))
    (out / "rig.glb").write_bytes(motion_to_glb(rig, empty, np.zeros((0, 3)), FPS, mesh=body_mesh(rig)))
    (out / "story.txt").write_text(golden.REQUEST["story"])
    scenes = GatewaySettings().scenes_dir
    runs = {"database": [], "rig": ["--rig", str(out / "rig.glb")]}
    for kind, extra in runs.items():
        cmd = [sys.executable, "-m", "storymotion.cli", "generate", str(out / "story.txt"),
               "--scene", str(scenes / f"{golden.REQUEST['scene_name']}.json"), "--seed", str(golden.REQUEST["seed"]),
               "--blend-method", golden.REQUEST["blend_method"], "-o", str(out / f"{kind}.bvh"),
               "-o", str(out / f"{kind}.glb"), *extra]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO, env=os.environ.copy())
        assert result.returncode == 0, result.stderr[-3000:]
    return {kind: (out / f"{kind}.bvh", out / f"{kind}.glb") for kind in runs}


def _bvh_positions(path: Path) -> dict[str, np.ndarray]:
    """World joint positions (metres) of frame FRAME of our BVH (motioncore's FK)."""
    motion = bvh_to_motion(read_bvh(path), unit_scale=1.0, collapse_static_root=False)
    positions, _ = forward_kinematics(motion.skeleton, motion.rotations[FRAME], motion.root_positions[FRAME])
    return dict(zip(motion.skeleton.joint_names, positions, strict=True))


def _node(script: str) -> str:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (scripts/setup-system.sh installs Debian's nodejs and npm)")
    module = {"validate_glb.mjs": "gltf-validator", "three_glb.mjs": "three"}[script]
    if not (HERE / "node_modules" / module / "package.json").is_file():
        pytest.skip(f"npm package {module} missing in tests/clients (scripts/setup-clients.sh runs npm ci there)")
    return node


@pytest.mark.parametrize("kind", ["database", "rig"])
def test_khronos_validator_finds_no_error_and_no_warning(outputs, kind: str) -> None:
    node = _node("validate_glb.mjs")
    glb = outputs[kind][1]
    result = subprocess.run([node, str(HERE / "validate_glb.mjs"), str(glb)], capture_output=True, text=True,
                            timeout=120, cwd=HERE)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"]
    assert report["info"]["animationCount"] == 1 and report["info"]["hasSkins"]
    assert report["info"]["totalTriangleCount"] > 1000


@pytest.mark.parametrize("kind", ["database", "rig"])
def test_threejs_plays_the_glb_where_our_bvh_is(outputs, kind: str) -> None:
    node = _node("three_glb.mjs")
    bvh, glb = outputs[kind]
    result = subprocess.run([node, str(HERE / "three_glb.mjs"), str(glb), str(FRAME), str(FPS)],
                            capture_output=True, text=True, timeout=120, cwd=HERE)
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout)
    expected = _bvh_positions(bvh)
    assert seen["skinned"] == 1 and seen["vertices"] > 1000 and "storymotion" in seen["extras"]
    assert seen["bones"] == [_sanitized(n) for n in expected]
    assert seen["tracks"] == len(expected) + 1  # every joint's rotation and the root's translation
    for name, position in expected.items():
        assert seen["positions"][_sanitized(name)] == pytest.approx(position, abs=1e-3), name


@pytest.mark.parametrize("kind", ["database", "rig"])
def test_blender_imports_the_glb_where_our_bvh_is(outputs, kind: str) -> None:
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("Blender is not installed (scripts/setup-clients.sh installs Debian's blender)")
    bvh, glb = outputs[kind]
    result = subprocess.run(
        [blender, "-b", "--factory-startup", "--python", str(HERE / "blender_glb.py"), "--", str(glb), str(FRAME),
         str(FPS)],
        capture_output=True, text=True, timeout=300,
    )
    lines = [line for line in result.stdout.splitlines() if line.startswith("STORYMOTION ")]
    assert lines, result.stdout[-2000:] + result.stderr[-2000:]
    seen = json.loads(lines[0].split(" ", 1)[1])
    expected = _bvh_positions(bvh)
    assert seen["bones"] == list(expected) and seen["skinned"] == 1
    for name, position in expected.items():
        assert seen["positions"][name] == pytest.approx(position, abs=1e-3), name
