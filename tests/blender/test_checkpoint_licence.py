"""The blender's weights carry the licence and attribution of the motion data they were trained
on: the committed card and README, the card writer (`eval blend --card`), and
load_blender's checkpoint_info (GET /v1/blend/info's `checkpoint`)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

from motiondb.database import ATTRIBUTION
from services.blender.domain import load_blender
from services.blender.domain.checkpoint import save_checkpoint, weights_licence
from services.blender.settings import CHECKPOINT_DIR
from storymotion.commands.blender import card_document
from tests.blender.conftest import make_db, tiny_model

BANDAI = "Attribution-NonCommercial 4.0 International"  # how motiondb records the datasets' LICENSE
BANDAI_META = {"licences": {"bandai-1": BANDAI, "bandai-2": BANDAI}, "attribution": ATTRIBUTION}


def test_the_committed_card_names_the_licence_and_the_attribution() -> None:
    card = json.loads((Path(CHECKPOINT_DIR) / "card.json").read_text())
    assert card["licence"]["spdx"] == "CC-BY-NC-4.0"
    assert card["licence"]["url"] == "https://creativecommons.org/licenses/by-nc/4.0/"
    assert "Bandai-Namco-Research-Motiondataset" in card["attribution"] and "arXiv:2306.08861" in card["attribution"]
    # written by hand the way the card writer writes it, from the database's recorded licences
    assert {k: card[k] for k in ("licence", "attribution")} == weights_licence(BANDAI_META)
    assert set(card["checkpoints"]) == {"pmt", "pmt_no_pg", "pmt_no_pg_no_dam"}


def test_the_checkpoint_readme_states_the_licence() -> None:
    text = (Path(CHECKPOINT_DIR) / "README.md").read_text()
    section = text[text.index("## Licence and attribution"):text.index("## Training")]
    for needle in ("Bandai-Namco-Research-Motiondataset", "CC BY-NC 4.0", "arXiv:2306.08861", "non-commercial"):
        assert needle in section, needle


def test_the_card_writer_puts_the_databases_licence_on_the_card() -> None:
    blender = SimpleNamespace(db=SimpleNamespace(meta=BANDAI_META),
                              checkpoint_info={"file": "x/pmt.pt", "variants": {"pmt": {"file": "pmt.pt"}}})
    doc = card_document(blender, {"30": {}})
    assert doc["licence"]["name"].startswith("CC BY-NC 4.0") and doc["attribution"] == ATTRIBUTION
    assert doc["checkpoints"] == {"pmt": {"file": "pmt.pt"}} and doc["validation"] == {"30": {}}


def test_a_database_of_other_or_no_licences_is_said_as_recorded() -> None:
    other = weights_licence({"licences": {"studio": "All rights reserved"}, "attribution": "Studio takes"})
    assert other["licence"]["name"] == "All rights reserved" and other["licence"]["spdx"] is None
    assert other["attribution"] == "Studio takes"
    assert weights_licence({})["licence"]["name"].startswith("unknown")


def test_load_blender_exposes_the_licence(tmp_path, settings) -> None:  # fixtures
    db = make_db(tmp_path / "db")
    db.meta["licences"] = {"synthetic": BANDAI}
    folder = settings.blender_checkpoint_dir
    save_checkpoint(folder / "pmt.pt", tiny_model(), db.skeleton, db.version, {})
    info = load_blender(db, settings).checkpoint_info  # trained on this database: its licence
    assert info["licence"]["spdx"] == "CC-BY-NC-4.0" and info["attribution"] == ATTRIBUTION
    # a card beside the checkpoints says it for them (the shipped ones, whatever database is served)
    (folder / "card.json").write_text(json.dumps({"licence": {"spdx": "X"}, "attribution": "card's"}))
    info = load_blender(db, settings).checkpoint_info
    assert info["licence"] == {"spdx": "X"} and info["attribution"] == "card's"


def test_the_committed_card_says_what_its_table_was_measured_on():
    card = json.loads((Path(CHECKPOINT_DIR) / "card.json").read_text())
    assert card["split"]["name"] == "heldout" and "tuning data" in card["split"]["role"]
