"""GLB output and retargeting on the API (the real pipeline in process): POST /v1/generate with
format 'glb' and a `rig` (by name, inline BVH, inline GLB), GET /v1/rigs, GET
/v1/character.glb, jobs' 'glb' format, and the errors naming the field."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.settings import GatewaySettings
from motioncore.bvh import bvh_to_motion, read_bvh
from motioncore.glb import glb_motion
from motioncore.skeleton import forward_kinematics
from proto.v1.jobs import JobSpec
from tests.golden import golden

MANNEQUIN = GatewaySettings().rigs_dir / "mannequin.bvh"


@pytest.fixture(scope="module")
def client(real_pipeline):
    with TestClient(create_app(GatewaySettings(), pipeline=real_pipeline)) as c:
        yield c


def _post(client, **kw):
    return client.post("/v1/generate", json={**golden.REQUEST, **kw})


def test_glb_result_is_the_bvh_result_as_a_skinned_character(client) -> None:
    glb = _post(client, format="glb")
    assert glb.status_code == 200, glb.text
    assert glb.headers["content-type"] == "model/gltf-binary"
    assert 'filename="storymotion.glb"' in glb.headers["content-disposition"]
    bvh = _post(client, format="bvh")
    nframes = int(glb.headers["x-storymotion-frames"])
    assert nframes == int(bvh.headers["x-storymotion-frames"])
    rig, motion = glb_motion(glb.content)
    ours = bvh_to_motion(read_bvh(bvh.text), unit_scale=1.0)
    assert motion.nframes == ours.nframes == nframes
    a, _ = forward_kinematics(motion.skeleton, motion.rotations, motion.root_positions)
    b, _ = forward_kinematics(ours.skeleton, ours.rotations, ours.root_positions)
    assert np.abs(a - b).max() < 1e-3
    extras = json.loads(glb.content[20:20 + int.from_bytes(glb.content[12:16], "little")])["extras"]["storymotion"]
    assert "CC BY-NC" in extras["attribution"] and extras["nframes"] == nframes
    assert extras["plan"]["segments"] and extras["sources"] and extras["picks"]
    assert round(extras["plan"]["duration_s"] * 30) == nframes  # the plan as generated


def test_a_rig_by_name_gives_every_format_its_skeleton(client) -> None:
    rigs = client.get("/v1/rigs").json()
    assert [r["name"] for r in rigs] == ["mannequin"] and rigs[0]["format"] == "bvh"
    assert "unit cm" in rigs[0]["note"] and 0.9 < rigs[0]["leg_scale"] < 1.2
    names = [j.name for j in read_bvh(MANNEQUIN).joints]
    bvh = _post(client, format="bvh", rig={"name": "mannequin"})
    assert bvh.status_code == 200, bvh.text
    assert [j.name for j in read_bvh(bvh.text).joints] == names
    result = _post(client, format="json", rig={"name": "mannequin"}).json()
    assert result["skeleton"]["joint_names"] == names
    assert len(result["frames"][0]["rotations"]) == len(names)
    glb = _post(client, format="glb", rig={"name": "mannequin"})
    rig, motion = glb_motion(glb.content)
    assert rig.skeleton.joint_names == tuple(names) and motion.nframes == result["nframes"]
    # the frames are the same motion on the same rig whatever the format
    frame = result["frames"][50]
    a, _ = forward_kinematics(rig.skeleton, np.asarray(frame["rotations"]), np.asarray(frame["root"]))
    b, _ = forward_kinematics(rig.skeleton, motion.rotations[50], motion.root_positions[50])
    assert np.abs(a - b).max() < 1e-3
    character = client.get("/v1/character.glb", params={"rig": "mannequin"})
    assert character.status_code == 200 and character.content[:4] == b"glTF"


def test_inline_rigs_bvh_and_glb(client) -> None:
    text = MANNEQUIN.read_text()
    by_bvh = _post(client, format="json", rig={"bvh": text}).json()
    as_glb = _post(client, format="glb", rig={"bvh": text}).content
    by_glb = _post(client, format="json", rig={"glb_base64": base64.b64encode(as_glb).decode()}).json()
    assert by_glb["skeleton"]["joint_names"] == by_bvh["skeleton"]["joint_names"]
    for k in (0, 60):
        a, b = by_bvh["frames"][k], by_glb["frames"][k]
        assert a["root"] == pytest.approx(b["root"], abs=1e-4)


def test_rig_errors_name_the_field(client) -> None:
    r = _post(client, format="bvh", rig={"name": "robot"})
    assert r.status_code == 404 and r.json()["error"]["field"] == "rig.name"
    assert "mannequin" in r.json()["error"]["message"]
    r = _post(client, format="bvh", rig={"bvh": "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 1\n"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "rig.bvh", r.text
    r = _post(client, format="bvh", rig={"glb_base64": "not base64!"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "rig.glb_base64"
    r = _post(client, format="bvh", rig={"name": "mannequin", "bvh": "x"})
    assert r.status_code == 422
    r = _post(client, format="bvh", rig={"name": "mannequin", "joint_map": {"left_ankle": "nope"}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "rig.joint_map", r.text
    assert client.get("/v1/character.glb", params={"rig": "robot"}).status_code == 404


def test_jobs_take_the_glb_format_and_a_rig() -> None:
    spec = JobSpec(**{**golden.REQUEST, "format": "glb", "rig": {"name": "mannequin"}})
    assert spec.format == "glb" and spec.rig is not None and spec.rig.name == "mannequin"


def test_a_looping_glb_rig_is_a_422_at_once_and_the_gateway_still_serves(client) -> None:
    from tests.motioncore.test_glb import looping_rig_glbs

    for case, data in looping_rig_glbs().items():
        r = _post(client, format="bvh", rig={"glb_base64": base64.b64encode(data).decode()})
        assert r.status_code == 422, (case, r.text)
        assert r.json()["error"]["field"] == "rig.glb_base64", case
    assert _post(client, format="bvh").status_code == 200
