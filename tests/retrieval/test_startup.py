"""A generation starts fast: the matching autoencoder ships trained
(with its card and licence), the matcher's arrays and FAISS indexes are derived once and then
memory-mapped, and the text model is loaded only for a text that is no caption."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import faiss
import numpy as np
import pytest

from services.retrieval.domain import artifacts, autoencoder
from services.retrieval.training import autoencoder as training
from tests.retrieval.conftest import SIZES

ROOT = Path(__file__).resolve().parents[2]
CHECKPOINTS = ROOT / "services" / "retrieval" / "checkpoints"


def test_the_shipped_autoencoder_has_its_card() -> None:
    file = CHECKPOINTS / "autoencoder.pt"
    card = json.loads((CHECKPOINTS / "card.json").read_text())
    assert card["file"] == "autoencoder.pt" and card["size_bytes"] == file.stat().st_size
    checkpoint = autoencoder.load_checkpoint(file)
    assert checkpoint["db_version"] == card["db_version"] and len(checkpoint["joint_names"]) == 21
    assert card["training"]["epochs"][-1]["validation_mse"] < card["training"]["epochs"][0]["validation_mse"]
    readme = (CHECKPOINTS / "README.md").read_text()
    for must in ("CC BY-NC 4.0", "non-commercial", "Bandai-Namco-Research-Motiondataset", "storymotion train features"):
        assert must in readme and must in card["licence"] + card["data"] + card["retrain"], must


def test_a_first_build_encodes_with_the_shipped_autoencoder(motion_db, tmp_path, monkeypatch) -> None:
    def no_training(*args, **kwargs):
        raise AssertionError("trained although a fitting autoencoder ships")

    monkeypatch.setattr(training, "train_features", no_training)
    checkpoint = artifacts.autoencoder_for(motion_db, tmp_path)
    assert checkpoint["joint_names"] == list(motion_db.skeleton.joint_names)
    assert (tmp_path / "autoencoder.pt").read_bytes() == (CHECKPOINTS / "autoencoder.pt").read_bytes()
    assert json.loads((tmp_path / "autoencoder.json").read_text())["source"].endswith("autoencoder.pt")


def test_another_skeleton_does_not_take_the_shipped_autoencoder(motion_db) -> None:
    class Other:
        skeleton = type("S", (), {"joint_names": ("Hips", "Head"), "njoints": 2})()

    assert artifacts.shipped_autoencoder(motion_db) is not None
    assert artifacts.shipped_autoencoder(Other()) is None


def _plan():
    from services.scheduler.domain import Scheduler

    scene = (ROOT / "examples" / "scenes" / "park.json").read_text()
    return Scheduler().plan("He walks to the fountain. He waves his right hand. He sits on the bench.", scene)


def test_matcher_arrays_are_memory_mapped_and_the_text_model_stays_unloaded(motion_db, retrieval_settings) -> None:
    from services.retrieval.domain import load_matcher

    first = load_matcher(motion_db, retrieval_settings)  # derives the arrays the first time (writable folder)
    again = load_matcher(motion_db, retrieval_settings)
    assert isinstance(again.normalised, np.memmap), type(again.normalised)
    lists = faiss.downcast_InvertedLists(again.indexes["locomotion"].index.invlists)
    assert type(lists).__name__ == "OnDiskInvertedLists"
    plan = _plan()
    picks_a = [p.model_dump() for p in first.match_plan(plan, seed=3)]
    picks_b = [p.model_dump() for p in again.match_plan(plan, seed=3)]
    assert picks_a == picks_b  # memory-mapped or computed: the same picks
    assert not again.text.model.loaded, "a rules plan's texts are captions: no model needed"
    np.testing.assert_array_equal(np.asarray(first.normalised), np.asarray(again.normalised))
    # a free text still works: the model loads then
    assert again.text.embed("a person strolls in the park").shape == (1, 384) and again.text.model.loaded


# Not imported by a CLI generate of a rules plan to BVH (its start): the text
# model, the web stack, the LLM's HTTP client (httpx pulls rich and pygments for its own CLI),
# the GLB writer's pygltflib.
NOT_LOADED = ("sentence_transformers", "transformers", "fastapi", "httpx", "pygltflib")


def test_a_cli_generation_does_not_load_the_text_model(tmp_path: Path) -> None:
    story = tmp_path / "story.txt"
    story.write_text("He walks to the fountain. He waves his right hand.")
    code = (
        "import sys, runpy\n"
        "sys.argv = ['storymotion', 'generate', sys.argv[1], '--scene', 'examples/scenes/park.json',\n"
        "            '-o', sys.argv[2]]\n"
        "try:\n    runpy.run_module('storymotion.cli', run_name='__main__')\n"
        "except SystemExit as e:\n    assert not e.code, e.code\n"
        f"print(sorted(set({NOT_LOADED!r}) & set(sys.modules)) or 'NOT LOADED')\n"
    )
    r = subprocess.run([sys.executable, "-c", code, str(story), str(tmp_path / "out.bvh")], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, env={**os.environ})
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip().splitlines()[-1] == "NOT LOADED", r.stdout


@pytest.mark.parametrize("size", SIZES)
def test_a_first_build_takes_no_training(size, request, tmp_path, monkeypatch) -> None:
    """The whole first build with the shipped autoencoder (minutes before: it trained); full: the
    whole database (slow), quick: a six-clip one (make test)."""
    from runtime.text_encoder import LazyTextModel

    db = request.getfixturevalue("motion_db" if size == "full" else "small_db")
    monkeypatch.setattr(training, "train_features", lambda *a, **k: (_ for _ in ()).throw(AssertionError("trained")))
    manifest = artifacts.build_artifacts(db, tmp_path / "retrieval", LazyTextModel())
    assert manifest["autoencoder"]["source"].endswith("autoencoder.pt")
