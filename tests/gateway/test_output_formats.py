"""The output-format registry: a format registered in one place is served everywhere a
format is (POST /v1/generate through the embedded pipeline, the schema, the CLI's suffixes;
batch jobs: tests/jobs/test_registered_format.py), with the entry's media type, file name and
prematching."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError
from typer.testing import CliRunner

from gateway.app import create_app
from gateway.encoders import ENCODERS
from gateway.formats import FormatSpec, format_for_suffix, formats, register_format, unregister_format
from gateway.settings import GatewaySettings
from proto.v1.gateway import JOB_RESULT_FORMATS, MEDIA_TYPES, GenerateRequest
from proto.v1.jobs import JobSpec

SHORT = "He walks to the fountain. He waves his right hand for three seconds."


def encode_roots_csv(generation) -> object:  # a Generation
    """A toy format: the frame count first (known only when every pick is made), then one
    `frame,x,y,z` line of the root per frame."""
    yield f"frames,{generation.nframes}\n".encode()
    for kind, chunk in generation.events():
        if kind == "frames":
            yield "".join(f"{chunk.start_frame + i},{x:.5f},{y:.5f},{z:.5f}\n"
                          for i, (x, y, z) in enumerate(chunk.root_positions.tolist())).encode()


@contextmanager
def registered_toy_format() -> Iterator[FormatSpec]:
    """The toy format registered for the `with` block (shared with the jobs' test)."""
    fmt = register_format(FormatSpec("roots_csv", "text/csv", encode_roots_csv, (".csv",), prematched=True,
                                     file=True, job_result=True))
    try:
        yield fmt
    finally:
        unregister_format("roots_csv")


@pytest.fixture()
def toy_format():
    with registered_toy_format() as fmt:
        yield fmt


def test_the_built_in_formats_are_protos() -> None:
    # proto's tables are what clients that validate with proto alone know: the same names
    assert [f.name for f in formats()] == list(MEDIA_TYPES)
    assert all(MEDIA_TYPES[f.name] == f.media_type for f in formats())
    assert sorted(f.name for f in formats() if f.job_result) == sorted(JOB_RESULT_FORMATS) == ["bvh", "glb", "json"]
    assert {f.name for f in formats() if f.prematched} == {"bvh", "glb"}
    assert format_for_suffix(".JSONL").name == "ndjson" and format_for_suffix(".gif") is None


def test_registering_makes_every_table_know_it(toy_format) -> None:
    assert GenerateRequest(story="x", scene_name="park", format="roots_csv").format == "roots_csv"
    assert JobSpec(story="x", scene_name="park", format="roots_csv").format == "roots_csv"
    assert "roots_csv" in GenerateRequest.model_json_schema()["properties"]["format"]["enum"]
    assert ENCODERS["roots_csv"] is encode_roots_csv and format_for_suffix(".CSV") is toy_format
    with pytest.raises(ValueError, match="suffix .bvh"):
        register_format(FormatSpec("other", "text/plain", encode_roots_csv, (".bvh",)))
    unregister_format("roots_csv")
    with pytest.raises(ValidationError, match="literal_error|Input should be"):
        GenerateRequest(story="x", scene_name="park", format="roots_csv")
    assert "roots_csv" not in JOB_RESULT_FORMATS and "roots_csv" not in ENCODERS


def test_generate_serves_a_registered_format_through_the_embedded_pipeline(real_pipeline, toy_format) -> None:
    client = TestClient(create_app(GatewaySettings(), pipeline=real_pipeline))
    body = {"story": SHORT, "scene_name": "park", "blend_method": "inertialization", "format": "roots_csv"}
    r = client.post("/v1/generate", json=body)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/csv")
    assert 'filename="storymotion.csv"' in r.headers["content-disposition"]
    head, *lines = r.text.splitlines()
    # prematched: the count stated before the first frame is the count that came
    assert head == f"frames,{len(lines)}" and int(r.headers["X-StoryMotion-Frames"]) == len(lines) > 30
    assert [int(line.split(",")[0]) for line in lines] == list(range(len(lines)))
    # the same roots as the JSON result of the same request
    frames = client.post("/v1/generate", json={**body, "format": "json"}).json()["frames"]
    assert [float(v) for v in lines[-1].split(",")[1:]] == pytest.approx(frames[-1]["root"], abs=2e-5)



def test_the_cli_writes_a_registered_format_by_its_suffix(tmp_path, monkeypatch, toy_format) -> None:
    import gateway.pipeline.factory as factory
    from storymotion.cli import build_cli
    from tests.gateway.fakes import SCENE, fake_pipeline

    monkeypatch.setattr(factory, "build_pipeline", lambda settings, stages=None, db=None: fake_pipeline())
    (tmp_path / "story.txt").write_text("Walk to the gate. Walk on.")
    (tmp_path / "scene.json").write_text(SCENE.model_dump_json())
    args = ["generate", str(tmp_path / "story.txt"), "--scene", str(tmp_path / "scene.json"), "--blend-method", "pmt"]
    r = CliRunner().invoke(build_cli(), [*args, "-o", str(tmp_path / "roots.CSV")])
    assert r.exit_code == 0, r.output
    head, *lines = (tmp_path / "roots.CSV").read_text().splitlines()
    assert head == "frames,120" and len(lines) == 120
    unregister_format("roots_csv")
    r = CliRunner().invoke(build_cli(), [*args, "-o", str(tmp_path / "again.csv")])
    assert r.exit_code == 2 and "--out must end in one of" in r.output and ".csv" not in r.output.split("got")[0]
