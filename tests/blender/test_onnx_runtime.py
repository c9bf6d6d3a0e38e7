"""The ONNX runtime: the exported network computes what the torch model computes, the export is
cached per checkpoint content, and serving (the CLI's generate included) never imports torch."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from services.blender.domain import CheckpointError, load_blender, onnx_export, onnx_runtime
from services.blender.domain.checkpoint import load_network, save_checkpoint
from services.blender.domain.onnx_export import probe_batch
from services.blender.domain.onnx_runtime import OnnxNetwork
from services.blender.settings import BlenderSettings
from tests.blender.conftest import synthetic_skeleton, tiny_model

REPO = Path(__file__).resolve().parents[2]


def _saved(tmp_path: Path, mode: str = "pmt", seed: int = 0) -> tuple[Path, torch.nn.Module]:
    model = tiny_model(mode, seed=seed)
    path = tmp_path / f"{mode}-{seed}.pt"
    save_checkpoint(path, model, synthetic_skeleton(), "v-test", {"steps": 1})
    return path, model


@pytest.mark.parametrize("mode", ["pmt", "no_pg", "no_pg_no_dam"])
def test_exported_network_matches_torch_on_other_batches_and_lengths(tmp_path, mode):
    path, model = _saved(tmp_path, mode)
    network, info = load_network(path, synthetic_skeleton(), runtime="onnx", iterations=3, cache_dir=tmp_path / "c")
    assert isinstance(network, OnnxNetwork) and info["db_version"] == "v-test" and network.cfg == model.cfg
    for seed, lengths in enumerate([(1,), (70, 3, 45, 17, 30), (30,) * 8]):
        x, nmissing, nvalid = probe_batch(model.cfg.frame_size, model.cfg.context_frames, model.cfg.target_frames,
                                          lengths, seed=10 + seed)
        expected = model.infer(x, nmissing, nvalid, 3)
        got = network.infer(x, nmissing, nvalid, 3)
        assert got.shape == expected.shape == x.shape
        np.testing.assert_allclose(got, expected, atol=1e-4, rtol=0)
        # the generated frames really differ from the input: the comparison is not of copies
        assert np.abs(got - x)[:, model.cfg.context_frames].max() > 1e-3


def test_other_iteration_counts_are_other_exports_made_on_first_use(tmp_path):
    path, model = _saved(tmp_path)
    one, _ = load_network(path, None, runtime="onnx", iterations=1, cache_dir=tmp_path / "c")
    three, _ = load_network(path, None, runtime="onnx", iterations=3, cache_dir=tmp_path / "c")
    x, nmissing, nvalid = probe_batch(model.cfg.frame_size, model.cfg.context_frames, model.cfg.target_frames, (20,))
    np.testing.assert_allclose(one.infer(x, nmissing, nvalid, 1), model.infer(x, nmissing, nvalid, 1), atol=1e-4)
    assert np.abs(one.infer(x, nmissing, nvalid, 1) - three.infer(x, nmissing, nvalid, 3)).max() > 1e-4
    assert len(list((tmp_path / "c").iterdir())) == 2
    # another count than the loaded one (an evaluation's "pmt@r2") is exported on its first use
    np.testing.assert_allclose(three.infer(x, nmissing, nvalid, 2), model.infer(x, nmissing, nvalid, 2), atol=1e-4)
    assert len(list((tmp_path / "c").iterdir())) == 3


def test_export_is_cached_per_checkpoint_content(tmp_path, monkeypatch):
    cache = tmp_path / "c"
    path, _ = _saved(tmp_path)
    load_network(path, None, runtime="onnx", iterations=3, cache_dir=cache)
    entries = list(cache.iterdir())
    assert len(entries) == 1 and {p.name for p in entries[0].iterdir()} == {"network.onnx", "info.json"}

    def no_export(*args, **kwargs):
        raise AssertionError("exported again")

    monkeypatch.setattr(onnx_export, "export_network", no_export)
    load_network(path, None, runtime="onnx", iterations=3, cache_dir=cache)  # served from the cache
    # another checkpoint in the same file (retrained): another entry, exported anew
    save_checkpoint(path, tiny_model(seed=1), synthetic_skeleton(), "v-test", {"steps": 2})
    with pytest.raises(AssertionError, match="exported again"):
        load_network(path, None, runtime="onnx", iterations=3, cache_dir=cache)
    monkeypatch.undo()
    _, info = load_network(path, None, runtime="onnx", iterations=3, cache_dir=cache)
    assert info["meta"]["steps"] == 2 and len(list(cache.iterdir())) == 2
    # an unreadable entry is exported again, not served
    entry = onnx_runtime.cache_entry(path, 3, cache)
    (entry / "info.json").write_text("{not json")
    _, info = load_network(path, None, runtime="onnx", iterations=3, cache_dir=cache)
    assert info["meta"]["steps"] == 2 and json.loads((entry / "info.json").read_text())["meta"]["steps"] == 2


def test_an_unwritable_cache_serves_the_export_from_memory_and_says_so(tmp_path, caplog):
    path, model = _saved(tmp_path)
    not_a_folder = tmp_path / "cache-is-a-file"
    not_a_folder.write_text("")
    with caplog.at_level("WARNING", logger="storymotion.blender"):
        network, _ = load_network(path, None, runtime="onnx", iterations=3, cache_dir=not_a_folder)
    assert "cannot keep the ONNX export" in caplog.text and "STORYMOTION_BLENDER_ONNX_CACHE_DIR" in caplog.text
    x, nmissing, nvalid = probe_batch(model.cfg.frame_size, model.cfg.context_frames, model.cfg.target_frames, (25,))
    np.testing.assert_allclose(network.infer(x, nmissing, nvalid, 3), model.infer(x, nmissing, nvalid, 3), atol=1e-4)


def test_an_export_that_disagrees_with_torch_is_refused_and_not_cached(tmp_path, monkeypatch):
    path, _ = _saved(tmp_path)
    monkeypatch.setattr(onnx_runtime, "PARITY_TOLERANCE", -1.0)
    with pytest.raises(CheckpointError, match="ONNX export differs from the torch model"):
        load_network(path, None, runtime="onnx", iterations=3, cache_dir=tmp_path / "c")
    assert not (tmp_path / "c").exists() or not any(p.name.endswith("-v1") for p in (tmp_path / "c").iterdir())


def test_skeleton_and_missing_file_are_checked_from_the_cache_too(tmp_path):
    from tests.blender.conftest import OFFSETS

    path, _ = _saved(tmp_path)
    load_network(path, synthetic_skeleton(), runtime="onnx", iterations=3, cache_dir=tmp_path / "c")
    offsets = np.array(OFFSETS, dtype=float)
    offsets[14, 0] *= 1.2
    with pytest.raises(CheckpointError, match="another skeleton.*rest offsets"):
        load_network(path, synthetic_skeleton(offsets), runtime="onnx", iterations=3, cache_dir=tmp_path / "c")
    with pytest.raises(CheckpointError, match="no blender checkpoint at"):
        load_network(tmp_path / "none.pt", None, runtime="onnx", iterations=3, cache_dir=tmp_path / "c")


def test_both_runtimes_blend_the_same_frames(synth_db, settings):
    from proto.v1.blend import BlendSegment
    from proto.v1.common import ClipRef

    folder = settings.blender_checkpoint_dir
    save_checkpoint(folder / "pmt.pt", tiny_model(), synthetic_skeleton(), synth_db.version, {})
    segments = [
        BlendSegment(clip=ClipRef(db_version=synth_db.version, clip_id=c.id, start=0, stop=c.nframes), segment_index=i)
        for i, c in enumerate(synth_db.clips[:3])
    ]
    frames = {}
    for runtime in ("onnx", "torch"):
        blender = load_blender(synth_db, settings.model_copy(update={"blender_runtime": runtime}))
        assert blender.checkpoint_info["runtime"] == runtime
        chunks = blender.blend_refs(segments, "pmt", 20)
        frames[runtime] = (np.concatenate([c.rotations for c in chunks]),
                           np.concatenate([c.root_positions for c in chunks]))
    assert isinstance(load_blender(synth_db, settings).models["pmt"], OnnxNetwork)  # the default
    np.testing.assert_allclose(frames["onnx"][0], frames["torch"][0], atol=1e-4)
    np.testing.assert_allclose(frames["onnx"][1], frames["torch"][1], atol=1e-4)


def test_an_unknown_runtime_names_the_setting(monkeypatch):
    with pytest.raises(ValidationError, match="blender_runtime"):
        BlenderSettings(blender_runtime="tensorflow")
    monkeypatch.setenv("STORYMOTION_BLENDER_RUNTIME", "tensorflow")
    with pytest.raises(ValidationError, match="blender_runtime"):
        BlenderSettings()


GENERATE_THEN_REPORT_TORCH = """
import sys
from storymotion.cli import main
sys.argv = ["storymotion", "generate", sys.argv[1], "--scene", sys.argv[2], "-o", sys.argv[3]]
try:
    main()
except SystemExit as exc:
    if exc.code:
        raise
print("TORCH-IMPORTED=" + str("torch" in sys.modules))
"""


@pytest.mark.fulldb
def test_cli_generate_runs_the_committed_model_without_importing_torch(motion_db, tmp_path):
    story = tmp_path / "story.txt"
    story.write_text("He walks to the fountain. He waves his right hand.\n")
    scene = REPO / "examples" / "scenes" / "park.json"
    runs = []
    for attempt in ("first", "second"):  # the first may export the checkpoints (that imports torch)
        out = tmp_path / f"{attempt}.bvh"
        done = subprocess.run([sys.executable, "-c", GENERATE_THEN_REPORT_TORCH, str(story), str(scene), str(out)],
                              capture_output=True, text=True, timeout=300, cwd=REPO)
        assert done.returncode == 0, done.stderr[-3000:]
        runs.append((done.stdout, out.read_text()))
    assert "TORCH-IMPORTED=False" in runs[1][0], runs[1][0]
    assert "blend method pmt" in runs[1][0] and runs[0][1] == runs[1][1]
