"""`storymotion generate` writes BVH / JSON and reports metrics; errors exit non-zero with the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from motioncore.bvh import read_bvh
from storymotion.cli import build_cli
from tests.gateway.fakes import SCENE, fake_pipeline


@pytest.fixture
def cli(monkeypatch: pytest.MonkeyPatch):
    import gateway.pipeline.factory as factory

    monkeypatch.setattr(factory, "build_pipeline", lambda settings, stages=None, db=None: fake_pipeline())
    return build_cli()


def write_inputs(tmp_path: Path, story: str = "Walk to the gate. Walk on.") -> tuple[Path, Path]:
    (tmp_path / "story.txt").write_text(story)
    (tmp_path / "scene.json").write_text(SCENE.model_dump_json())
    return tmp_path / "story.txt", tmp_path / "scene.json"


def test_generate_bvh_and_json(cli, tmp_path: Path) -> None:
    story, scene = write_inputs(tmp_path)
    runner = CliRunner()
    r = runner.invoke(
        cli,
        [
            "generate",
            str(story),
            "--scene",
            str(scene),
            "-o",
            str(tmp_path / "a.bvh"),
            "--blend-method",
            "pmt",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["frames"] == 120 and set(summary["metrics"]) == {
        "trajectory_error_m",
        "foot_sliding_mps",
        "physics_error_m",
    }
    assert read_bvh(tmp_path / "a.bvh").nframes == 120
    r = runner.invoke(
        cli, ["generate", str(story), "--scene", str(scene), "-o", str(tmp_path / "a.json"), "--seed", "2"]
    )
    assert r.exit_code == 0, r.output
    assert "trajectory error" in r.stdout
    result = json.loads((tmp_path / "a.json").read_text())
    assert len(result["frames"]) == 120 and result["picks"][0]["clip"]["clip_id"] == 2


def test_generate_errors_name_the_field(cli, tmp_path: Path) -> None:
    story, scene = write_inputs(tmp_path, story="We explode.")
    runner = CliRunner()
    r = runner.invoke(cli, ["generate", str(story), "--scene", str(scene), "-o", str(tmp_path / "a.bvh")])
    assert r.exit_code == 2 and "field: story" in r.output
    r = runner.invoke(cli, ["generate", str(story), "--scene", str(scene), "-o", str(tmp_path / "a.gif")])
    assert r.exit_code == 2 and "--out" in r.output
    r = runner.invoke(
        cli, ["generate", str(tmp_path / "none.txt"), "--scene", str(scene), "-o", str(tmp_path / "a.bvh")]
    )
    assert r.exit_code == 2


def test_generate_several_outputs_in_one_run(cli, tmp_path: Path) -> None:
    story, scene = write_inputs(tmp_path)
    r = CliRunner().invoke(
        cli,
        [
            "generate",
            str(story),
            "--scene",
            str(scene),
            "-o",
            str(tmp_path / "b.bvh"),
            "-o",
            str(tmp_path / "b.json"),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    outputs = json.loads(r.stdout.strip().splitlines()[-1])["outputs"]
    assert [o["format"] for o in outputs] == ["bvh", "json"]
    assert read_bvh(tmp_path / "b.bvh").nframes == len(json.loads((tmp_path / "b.json").read_text())["frames"])
