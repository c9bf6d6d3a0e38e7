"""The blender domain: transitions between retrieved clips (paper Section 3.3, Appendix A).

Entry points:
    load_blender(db, settings) -> Blender       loads the checkpoints once, checks the skeleton
    Blender.blend_stream(picks, method, transition_frames) -> Iterator[FrameChunk]
    Blender.blend_refs(segments, ...) / Blender.blend_frames(clips, ...) -> list[FrameChunk]
Methods: the registry in transition_methods (zero_velocity, interpolation, inertialization,
pmt, pmt_no_pg, pmt_no_pg_no_dam built in).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from motiondb.database import MotionDatabase
from services.blender.domain.blend import Blender
from services.blender.domain.checkpoint import CheckpointError, load_network, weights_licence
from services.blender.domain.model_config import MaskMode, PMTConfig, TransitionNetwork
from services.blender.domain.transition_methods import learned_methods, method_names
from services.blender.domain.transitions import BlendError

log = logging.getLogger("storymotion.blender")

MAIN_METHOD = "pmt"  # the learned method whose checkpoint must exist when the model is asked for


def checkpoint_file(method: str) -> str:
    """File name of a learned method's checkpoint (transition_methods registers it)."""
    return learned_methods()[method].checkpoint or ""


def checkpoint_folder(db: MotionDatabase, settings) -> Path:  # noqa: ANN001 - BlenderSettings
    """Where the models are: `<database>/blender/` when a model was trained on this database
    there (`storymotion train blender` on a skeleton the shipped model does not fit), else
    settings.blender_checkpoint_dir."""
    own = Path(db.path) / "blender"
    return own if (own / checkpoint_file(MAIN_METHOD)).exists() else Path(settings.blender_checkpoint_dir)


def load_blender(db: MotionDatabase, settings) -> Blender:  # noqa: ANN001 - BlenderSettings
    """A Blender with the trained model (and the ablations whose checkpoints exist) loaded once.

    Raises CheckpointError when the main checkpoint is missing (and settings ask for the
    model) or when any checkpoint was trained on a skeleton other than the database's.
    """
    if not getattr(settings, "blender_load_model", True):
        return Blender(db, None, settings)
    runtime = str(getattr(settings, "blender_runtime", "onnx"))

    def load(path: Path) -> tuple[TransitionNetwork, dict]:
        return load_network(
            path, db.skeleton, runtime=runtime, iterations=int(getattr(settings, "blender_iterations", 3)),
            cache_dir=getattr(settings, "blender_onnx_cache_dir", None),
            threads=int(getattr(settings, "blender_threads", 0)),
        )

    folder = checkpoint_folder(db, settings)
    model, info = load(folder / checkpoint_file(MAIN_METHOD))
    if info.get("db_version") != db.version:
        log.warning(
            "blender checkpoint was trained on database %s; serving database %s", info.get("db_version"), db.version
        )
    variants = {}
    infos = {MAIN_METHOD: info}
    for name in learned_methods():
        path = folder / checkpoint_file(name)
        if name != MAIN_METHOD and path.exists():
            variants[name], infos[name] = load(path)
    blender = Blender(db, model, settings, variants)
    main = folder / checkpoint_file(MAIN_METHOD)
    blender.checkpoint_info = {
        "file": str(main),
        "size_bytes": main.stat().st_size,
        "db_version": info.get("db_version"),
        **_licence(folder, db, info),
        "parameters": info.get("meta", {}).get("parameters"),
        "runtime": runtime,
        "config": info.get("config"),
        "variants": {
            name: {
                "file": checkpoint_file(name),
                "size_bytes": (folder / checkpoint_file(name)).stat().st_size,
                "db_version": i.get("db_version"),
                "config": i.get("config"),
                "training": {k: v for k, v in i.get("meta", {}).items()},
            }
            for name, i in infos.items()
        },
    }
    return blender


def _licence(folder: Path, db: MotionDatabase, info: dict) -> dict:
    """The weights' licence and attribution: the card's beside the checkpoints (the shipped
    ones), else the database's when they were trained on it; empty when neither says."""
    try:
        card = json.loads((folder / "card.json").read_text())
    except (OSError, ValueError):
        card = {}
    if isinstance(card, dict) and "licence" in card:
        return {"licence": card["licence"], "attribution": card.get("attribution")}
    return weights_licence(db.meta) if info.get("db_version") == db.version else {}


__all__ = [
    "BlendError",
    "Blender",
    "CheckpointError",
    "MaskMode",
    "PMTConfig",
    "TransitionNetwork",
    "checkpoint_file",
    "checkpoint_folder",
    "learned_methods",
    "method_names",
    "load_blender",
]
