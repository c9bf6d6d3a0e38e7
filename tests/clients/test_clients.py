"""Real clients read the BVH the pipeline writes (tests/golden/story.bvh): Blender and three.js.

Both must see the database's joints and the plan's frame count. Set-up:
scripts/setup-clients.sh (Debian `blender`; `npm ci` here for three.js).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from motioncore.bvh import read_bvh
from tests.golden import golden

HERE = Path(__file__).resolve().parent


def expected() -> tuple[list[str], int, list[float]]:
    lines = golden.NDJSON.read_text().splitlines()
    plan = json.loads(lines[0])
    done = json.loads(lines[-1])  # the stream's plan message has the estimate; done the frames it carried
    frame0 = json.loads(
        golden.NDJSON.read_text().splitlines()[
            next(
                i
                for i, line in enumerate(golden.NDJSON.read_text().splitlines())
                if line.startswith('{"type":"frames"')
            )
        ]
    )
    assert done["type"] == "done"
    return plan["skeleton"]["joint_names"], done["nframes"], frame0["frames"][0]["root"]


def test_golden_bvh_agrees_with_the_golden_stream(motion_db) -> None:
    joints, nframes, _ = expected()
    bvh = read_bvh(golden.BVH)
    assert joints == list(motion_db.skeleton.joint_names) == [j.name for j in bvh.joints]
    assert bvh.nframes == nframes


def test_blender_imports_our_bvh() -> None:
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("Blender is not installed (scripts/setup-clients.sh installs Debian's blender)")
    result = subprocess.run(
        [blender, "-b", "--factory-startup", "--python", str(HERE / "blender_bvh.py"), "--", str(golden.BVH)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    lines = [line for line in result.stdout.splitlines() if line.startswith("STORYMOTION ")]
    assert lines, result.stdout[-2000:] + result.stderr[-2000:]
    seen = json.loads(lines[0].split(" ", 1)[1])
    joints, nframes, root = expected()
    assert seen["bones"] == joints
    assert seen["frames"] == nframes and seen["fps"] == pytest.approx(30.0)
    # Blender turns Y-up into Z-up: (x, y, z) -> (x, -z, y); the hips start where our stream says.
    x, y, z = root
    assert seen["root_head_first"] == pytest.approx([x, -z, y], abs=1e-3)


def test_threejs_bvhloader_reads_our_bvh() -> None:
    node = shutil.which("node")
    loader = HERE / "node_modules" / "three" / "examples" / "jsm" / "loaders" / "BVHLoader.js"
    if node is None or not loader.is_file():
        pytest.skip("node or npm `three` missing (scripts/setup-clients.sh runs npm ci in tests/clients)")
    result = subprocess.run(
        [node, str(HERE / "three_bvh.mjs"), str(golden.BVH)], capture_output=True, text=True, timeout=60, cwd=HERE
    )
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout)
    joints, nframes, root = expected()
    assert seen["bones"] == joints
    assert seen["frames"] == seen["rotation_frames"] == nframes
    assert seen["rotation_tracks"] == len(joints)
    assert seen["hips_first"] == pytest.approx(root, abs=1e-4)
