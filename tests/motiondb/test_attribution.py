"""Licence and attribution per source: a folder's own LICENSE / ATTRIBUTION file, else the
settings, else 'unknown'; the Bandai-Namco attribution only on Bandai-Namco data."""

from __future__ import annotations

import json
import shutil

from motiondb import open_database
from motiondb.build import build_database
from motiondb.database import ATTRIBUTION as BANDAI
from motiondb.sources import list_sources, source_terms

TAKE = "dataset-1_walk_normal_001.bvh"


def _user_folder(mocap, path):
    path.mkdir()
    shutil.copy(mocap / "bandai-1" / "data" / TAKE, path / "walk.bvh")
    (path / "captions.jsonl").write_text(json.dumps({"file": "walk.bvh", "captions": ["stroll"]}) + "\n")
    return path


def test_own_files_give_the_terms(mocap_dir, tmp_path):
    folder = _user_folder(mocap_dir, tmp_path / "studio")
    (folder / "LICENSE").write_text("Proprietary, Example Studio\n\nAll rights reserved.\n")
    (folder / "ATTRIBUTION").write_text("Motion data:\n  Example Studio mocap, 2026.\n")
    build_database(list_sources(folder, tmp_path / "cache"), tmp_path / "db", workers=1)
    s = open_database(tmp_path / "db").summary()
    assert s["licences"] == {"studio": "Proprietary, Example Studio"}
    assert s["attribution"] == "Motion data: Example Studio mocap, 2026." and "Bandai" not in s["attribution"]


def test_settings_then_unknown(mocap_dir, tmp_path):
    folder = _user_folder(mocap_dir, tmp_path / "studio")
    listing = list_sources(folder, tmp_path / "cache", licence="CC0", attribution="Mocap by A. Person")
    assert listing.licences == {"studio": "CC0"} and listing.attributions == {"studio": "Mocap by A. Person"}
    licence, words = source_terms(folder, "studio")
    assert licence == "unknown" and "unknown" in words and "Bandai" not in words
    build_database(list_sources(folder, tmp_path / "cache"), tmp_path / "db", workers=1)
    assert "STORYMOTION_MOCAP_ATTRIBUTION" in open_database(tmp_path / "db").summary()["attribution"]


def test_bandai_data_keeps_its_attribution(mocap_dir, tmp_path):
    licence, words = source_terms(mocap_dir / "bandai-1", "bandai-1")
    assert words == BANDAI and licence.startswith("Attribution-NonCommercial 4.0")
