"""A story with several characters through POST /v1/generate and `storymotion generate`, on the
real pipeline (the scheduler's cast planner, retrieval, blender)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from gateway.app import create_app
from gateway.settings import GatewaySettings
from motioncore.bvh import read_bvh
from proto.v1.cast import MIN_HIP_SEPARATION_M
from proto.v1.gateway import CastResult, GenerateResult

STORY = "Anna walks to the bench. Ben runs to the fountain and waves."


def _method(pipeline) -> str:
    return "pmt" if "pmt" in pipeline.stages.blender._blender.models else "inertialization"


@pytest.fixture(scope="module")
def client(real_pipeline):
    with TestClient(create_app(GatewaySettings(), pipeline=real_pipeline)) as c:
        yield c


def test_generate_json_gives_every_character(client, real_pipeline) -> None:
    r = client.post("/v1/generate", json={"story": STORY, "scene_name": "park", "format": "json",
                                          "blend_method": _method(real_pipeline)})
    assert r.status_code == 200, r.text
    result = CastResult.model_validate(r.json())
    assert [c.name for c in result.characters] == ["Anna", "Ben"]
    assert result.spacing.close_frames == 0 and result.spacing.min_hip_distance_m >= MIN_HIP_SEPARATION_M
    anna, ben = result.characters
    assert "bench" in {s.location for s in anna.plan.segments}
    assert "fountain" in {s.location for s in ben.plan.segments}
    assert any(s.action.startswith("wave") for s in ben.plan.segments)
    assert not any(s.action.startswith("wave") for s in anna.plan.segments)  # the verb is Ben's, not the hero's
    for c in result.characters:
        assert c.nframes == len(c.frames) and c.picks and all(t.arrived for t in c.timeline if t.arrived is not None)


def test_generate_streams_carry_the_character_and_one_skeleton_formats_are_a_422(client, real_pipeline) -> None:
    body = {"story": STORY, "scene_name": "park", "blend_method": _method(real_pipeline)}
    r = client.post("/v1/generate", json=body | {"format": "ndjson"})
    assert r.status_code == 200
    lines = [json.loads(x) for x in r.text.splitlines()]
    assert lines[0]["type"] == "cast" and lines[0]["characters"] == ["Anna", "Ben"]
    assert all(m.get("character") in ("Anna", "Ben") for m in lines[1:] if m["type"] != "cast")
    # the frames went out as they were final: the first cast message is not, the last one is
    assert lines[0]["final"] is False and lines[0]["spacing"] is None
    final = [m for m in lines[1:] if m["type"] == "cast"]
    assert len(final) == 1 and final[0]["final"] and final[0]["spacing"]["close_frames"] == 0
    assert [m["character"] for m in lines if m["type"] == "done"] == ["Anna", "Ben"]
    for fmt in ("bvh", "binary"):
        r = client.post("/v1/generate", json=body | {"format": fmt})
        assert r.status_code == 422 and r.json()["error"]["field"] == "format", r.text
    one = client.post("/v1/generate", json=body | {"story": "He walks to the bench.", "format": "json"})
    assert one.status_code == 200
    GenerateResult.model_validate(one.json())  # one character: the result as before
    assert "characters" not in one.json() and "character" not in one.json()


def test_cli_writes_a_bvh_per_character_and_one_glb(real_pipeline, monkeypatch, tmp_path: Path) -> None:
    import gateway.pipeline.factory as factory
    from storymotion.cli import build_cli

    monkeypatch.setattr(factory, "build_pipeline", lambda settings, stages=None, db=None: real_pipeline)
    out = tmp_path / "out.bvh"
    r = CliRunner().invoke(build_cli(), ["generate", "--text", STORY, "--scene-name", "park", "-o", str(out),
                                         "-o", str(tmp_path / "out.glb"), "--blend-method", _method(real_pipeline),
                                         "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    first = summary["outputs"][0]
    assert first["paths"] == [str(tmp_path / "out.Anna.bvh"), str(tmp_path / "out.Ben.bvh")]
    assert [c["name"] for c in first["characters"]] == ["Anna", "Ben"] and first["spacing"]["close_frames"] == 0
    for c, path in zip(first["characters"], first["paths"], strict=True):
        assert read_bvh(Path(path)).motion.shape[0] == c["frames"]
    assert not out.exists()
    assert (tmp_path / "out.glb").read_bytes()[:4] == b"glTF"


def test_a_batch_job_stores_the_cast_result(real_pipeline) -> None:
    import threading

    from gateway.jobs.runner import Progress, generate_result
    from gateway.security.limits import Limits
    from gateway.security.settings import SecuritySettings
    from proto.v1.jobs import JobSpec

    spec = JobSpec(story=STORY, scene_name="park", format="json", blend_method=_method(real_pipeline))
    out = generate_result(real_pipeline, spec, Limits.from_settings(SecuritySettings()), Progress(),
                          threading.Event())
    result = CastResult.model_validate_json(out.body)
    assert [c.name for c in result.characters] == ["Anna", "Ben"]
    assert out.report.nframes == result.nframes and out.report.metrics.trajectory_error_m == max(
        c.metrics.trajectory_error_m for c in result.characters)


def test_distributed_stages_give_the_same_cast(real_pipeline, real_stages, motion_db) -> None:
    """The stage services over HTTP (the scheduler's CastPlan answer, retrieval's busy clips in
    POST /v1/match) give the cast the embedded pipeline gives, frame for frame."""
    import numpy as np

    from gateway.pipeline.cast import start_cast
    from gateway.validation import check_request
    from proto.v1.gateway import GenerateRequest
    from tests.gateway.test_real_pipeline import distributed

    request = GenerateRequest(story="Anna walks to the kiosk. Ben follows her.", scene_name="park", format="json",
                              blend_method=_method(real_pipeline))
    embedded = start_cast(real_pipeline, request, check_request(real_pipeline, request).plan)
    with distributed(real_stages, motion_db) as pipeline:
        checked = check_request(pipeline, request)
        assert checked.plan.model_dump() == check_request(real_pipeline, request).plan.model_dump()
        remote = start_cast(pipeline, request, checked.plan)
    # Ben walks behind Anna on her path: he is matched after her, her clips excluded over the
    # frames she plays them (sent to the retrieval service as busy clips), and never again
    assert embedded.outcome.regenerations == remote.outcome.regenerations == 0
    assert remote.runs[1].busy and embedded.runs[1].busy == remote.runs[1].busy
    for a, b in zip(embedded.runs, remote.runs, strict=True):
        assert [p.clip for p in a.picks] == [p.clip for p in b.picks]
        assert np.allclose(a.root_xz(), b.root_xz(), atol=1e-5)


def test_distributed_stages_match_a_character_again_from_a_later_segment_as_the_embedded_retake(
        real_pipeline, real_stages, motion_db) -> None:
    """Ben is matched again from his second walk (a first pass that avoids nothing, as after a
    wait): embedded, the stages go on from his checkpoint there; over HTTP (not resumable) he is
    walked whole, his exclusions sent per segment to POST /v1/match. The picks are the same and
    the frames too."""
    import numpy as np

    from gateway.pipeline.cast import generate_cast
    from gateway.validation import check_request
    from proto.v1.gateway import GenerateRequest
    from tests.gateway.test_cast_generation import Unordered
    from tests.gateway.test_real_pipeline import distributed

    request = GenerateRequest(story="Anna walks to the kiosk while Ben walks to the playground. Then Anna runs to "
                              "the statue and Ben runs to the bench.", scene_name="park", seed=0,
                              blend_method=_method(real_pipeline), format="json")
    embedded = Unordered(real_pipeline, request, check_request(real_pipeline, request).plan).generate()
    ordered = generate_cast(real_pipeline, request, check_request(real_pipeline, request).plan)
    with distributed(real_stages, motion_db) as pipeline:
        remote = Unordered(pipeline, request, check_request(pipeline, request).plan).generate()
        remote_ordered = generate_cast(pipeline, request, check_request(pipeline, request).plan)
    # matched in order (as the gateway runs it), the cast over HTTP is the embedded one bit for bit
    assert ordered.regenerations == remote_ordered.regenerations == 0
    for a, b in zip(ordered.runs, remote_ordered.runs, strict=True):
        assert [p.clip for p in a.picks] == [p.clip for p in b.picks], a.name
        for field in ("root_positions", "rotations"):
            assert np.array_equal(np.concatenate([getattr(c, field) for c in a.chunks]),
                                  np.concatenate([getattr(c, field) for c in b.chunks])), (a.name, field)
    assert embedded.regenerations == remote.regenerations >= 1
    assert any(r.retaken_from for r in embedded.runs)
    assert any(b.start_segment for r in remote.runs for b in r.exclusions)
    for a, b in zip(embedded.runs, remote.runs, strict=True):
        assert [p.clip for p in a.picks] == [p.clip for p in b.picks], a.name
        for field in ("root_positions", "rotations"):
            assert np.array_equal(np.concatenate([getattr(c, field) for c in a.chunks]),
                                  np.concatenate([getattr(c, field) for c in b.chunks])), (a.name, field)
