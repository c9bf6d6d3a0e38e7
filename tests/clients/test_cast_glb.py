"""Real clients read the GLB of a story with several characters: the Khronos glTF-Validator
finds no error and no warning, three.js finds a skinned body per character and plays each
character's hips where its frames put them."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from gateway.encoders.cast import encode_cast_glb
from gateway.pipeline.cast import CastGeneration, generate_cast
from proto.v1.cast import CastMember, CastPlan
from proto.v1.gateway import GenerateRequest
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan_input import PlanInput
from tests.clients.test_glb_clients import HERE, _node

FRAME = 60


@pytest.fixture(scope="module")
def cast_glb(real_pipeline, tmp_path_factory):
    floor = open_floor_scene()

    def plan(position, facing, target):
        scene = floor.model_copy(update={"start": floor.start.model_copy(update={"position": position,
                                                                                  "facing": facing})})
        segments = [{"kind": "locomotion", "target": target}, {"kind": "action", "action": "bow"}]
        return real_pipeline.stages.scheduler.plan_input(PlanInput(segments=segments), scene,
                                                         real_pipeline.vocabulary())

    members = [CastMember(name="Anna", plan=plan([-2.0, 0.0], 0.0, [-2.0, 4.0])),
               CastMember(name="the old man", plan=plan([2.0, 0.0], 0.0, [2.0, 3.0]))]
    cast = CastPlan(scene="open-floor", duration_s=max(m.plan.duration_s for m in members), backend="rules",
                    characters=members)
    blend = "pmt" if "pmt" in real_pipeline.stages.blender._blender.models else "inertialization"
    request = GenerateRequest(story="two walk and bow", blend_method=blend, format="glb")
    generation = CastGeneration(real_pipeline, request, generate_cast(real_pipeline, request, cast))
    path = tmp_path_factory.mktemp("cast") / "cast.glb"
    path.write_bytes(b"".join(encode_cast_glb(generation)))
    return path, generation


def test_khronos_validator_finds_no_error_and_no_warning_in_a_cast_glb(cast_glb) -> None:
    node = _node("validate_glb.mjs")
    path, _ = cast_glb
    result = subprocess.run([node, str(HERE / "validate_glb.mjs"), str(path)], capture_output=True, text=True,
                            timeout=120, cwd=HERE)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"]
    assert report["info"]["animationCount"] == 1 and report["info"]["hasSkins"]


def test_threejs_finds_a_body_per_character_and_plays_the_first_where_its_frames_are(cast_glb) -> None:
    node = _node("three_glb.mjs")
    path, generation = cast_glb
    result = subprocess.run([node, str(HERE / "three_glb.mjs"), str(path), str(FRAME), str(generation.fps)],
                            capture_output=True, text=True, timeout=120, cwd=HERE)
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout)
    njoints = generation.pipeline.db.skeleton.njoints
    assert seen["skinned"] == 2 and seen["tracks"] == 2 * (njoints + 1) and "storymotion" in seen["extras"]
    anna = generation.runs[0]
    root = np.concatenate([c.root_positions for c in anna.chunks])[FRAME]
    hips = seen["bones"][0]
    assert hips.startswith("Anna_")
    assert seen["positions"][hips] == pytest.approx(root.tolist(), abs=1e-3)
