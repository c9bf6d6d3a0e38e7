"""Saving and loading model checkpoints, with the skeleton and database version they belong to.

A checkpoint is one torch file holding {"format", "config", "state_dict", "skeleton",
"db_version", "meta"}; `meta` carries training details and validation metrics. A checkpoint
trained on one skeleton is refused for a database of another (joint names, parents and rest
offsets must agree): its 6D rotations and FK would silently mean something else.

`load_network` loads one for serving, in a runtime: "onnx" (the default: its export, run by
onnxruntime, `onnx_runtime`) or "torch". torch is imported only where a function needs it, so
serving from an exported checkpoint never imports it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from motioncore.skeleton import Skeleton
from motiondb.database import ATTRIBUTION
from services.blender.domain.model_config import PMTConfig, TransitionNetwork

if TYPE_CHECKING:
    from services.blender.domain.model import PMTModel

FORMAT = 1
RUNTIMES = ("onnx", "torch")

# Licence names as motiondb records them (the datasets' LICENSE titles) -> name, SPDX id, deed.
_KNOWN_LICENCES = {
    "Attribution-NonCommercial 4.0 International": (
        "CC BY-NC 4.0 (Creative Commons Attribution-NonCommercial 4.0 International)", "CC-BY-NC-4.0",
        "https://creativecommons.org/licenses/by-nc/4.0/"),
}


def weights_licence(db_meta: dict) -> dict:
    """{"licence", "attribution"} of weights trained on a database (its meta.json): a model
    learnt from motion data is shared under the data's terms, so the blender's card and
    /v1/blend/info carry them (the shipped checkpoints: Bandai-Namco-Research-Motiondataset,
    CC BY-NC 4.0, non-commercial use only with attribution)."""
    datasets = dict(db_meta.get("licences") or {})
    names = sorted(set(datasets.values()))
    known = [_KNOWN_LICENCES.get(n) for n in names]
    return {
        "licence": {
            "name": "; ".join(k[0] if k else n for n, k in zip(names, known, strict=True))
                    or "unknown (the database records no licence)",
            "spdx": "; ".join(k[1] for k in known if k) or None,
            "url": "; ".join(k[2] for k in known if k) or None,
            "datasets": datasets,
            "terms": "The weights are trained on the motion data named in `attribution` and are shared under "
                     "its licence: keep the attribution, and use them (and what they generate) non-commercially "
                     "where that licence is NonCommercial.",
        },
        "attribution": db_meta.get("attribution", ATTRIBUTION),
    }


class CheckpointError(RuntimeError):
    """The checkpoint is missing, of another format, or does not fit the database."""


def save_checkpoint(path: Path, model: PMTModel, skeleton: Skeleton, db_version: str, meta: dict) -> None:
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(
        {
            "format": FORMAT,
            "config": model.cfg.to_dict(),
            "state_dict": {k: v.detach().clone() for k, v in model.state_dict().items()},
            "skeleton": skeleton.to_dict(),
            "db_version": db_version,
            "meta": meta,
        },
        tmp,
    )
    tmp.replace(path)  # readers never see a half-written file


def skeleton_mismatch(expected: Skeleton, found: Skeleton, tolerance_m: float = 1e-4) -> str | None:
    """A sentence saying how two skeletons differ, or None when they match."""
    if expected.joint_names != found.joint_names:
        from motioncore.joint_roles import few

        return (f"joint names differ: the checkpoint's {found.njoints} joints are {few(list(found.joint_names), 3)}, "
                f"the database's {expected.njoints} are {few(list(expected.joint_names), 3)}")
    if expected.parents != found.parents:
        return "joint parents differ between the checkpoint and the database"
    diff = float(np.max(np.abs(np.asarray(expected.offsets) - np.asarray(found.offsets))))
    if diff > tolerance_m:
        return f"rest offsets differ by up to {diff:.4f} m between the checkpoint and the database"
    return None


def existing_checkpoint(path: Path) -> Path:
    """`path`, or CheckpointError when there is no file there."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"no blender checkpoint at {path} (run `storymotion train blender`)")
    return path


def load_checkpoint(path: Path, skeleton: Skeleton | None = None) -> tuple[PMTModel, dict]:
    """(model in eval mode, the whole checkpoint dict without the weights).

    Raises CheckpointError when the file is missing or unreadable, or when `skeleton` is given
    and does not match the one the model was trained on.
    """
    import torch

    from services.blender.domain.model import PMTModel

    path = existing_checkpoint(path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # any unreadable file is the same error to the caller
        raise CheckpointError(f"cannot read blender checkpoint {path}: {exc}") from exc
    info = _checked_info(path, {k: v for k, v in data.items() if k != "state_dict"}, skeleton)
    model = PMTModel(info_config(path, info))
    try:
        model.load_state_dict(data["state_dict"])
    except RuntimeError as exc:  # torch names every tensor of another shape: say what that means first
        raise CheckpointError(
            f"checkpoint {path}: its weights do not fit its own config {info['config']}: {exc}") from exc
    model.eval()
    return model, info


def load_network(
    path: Path, skeleton: Skeleton | None, *, runtime: str = "onnx", iterations: int = 3,
    cache_dir: Path | None = None, threads: int = 1,
) -> tuple[TransitionNetwork, dict]:
    """(network for serving, checkpoint info) in `runtime` ("onnx": the export for `iterations`
    cached in `cache_dir`, made on first use; "torch": the checkpoint itself). The same errors
    as `load_checkpoint`."""
    if runtime == "torch":
        import torch

        if threads > 0:
            torch.set_num_threads(threads)
        return load_checkpoint(path, skeleton)
    if runtime != "onnx":
        raise ValueError(f"blender_runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
    if cache_dir is None:
        raise ValueError("the onnx runtime needs a cache folder for the exported network")
    from services.blender.domain.onnx_runtime import OnnxNetwork, exported_checkpoint

    onnx_path, info = exported_checkpoint(path, iterations, cache_dir)
    info = _checked_info(Path(path), info, skeleton)
    network = OnnxNetwork(Path(path), info_config(Path(path), info), cache_dir, threads, {iterations: onnx_path})
    return network, info


def info_config(path: Path, info: dict) -> PMTConfig:
    """The architecture a checkpoint's weights were built with (its "config"), checked field by
    field: CheckpointError naming the field when one is missing, unknown or not a number."""
    config = info.get("config")
    if not isinstance(config, dict):
        raise CheckpointError(f"checkpoint {path} holds no config (the network's architecture)")
    try:
        return PMTConfig.from_dict(config)
    except ValueError as exc:
        raise CheckpointError(f"checkpoint {path}: {exc}") from exc


def _checked_info(path: Path, info: dict, skeleton: Skeleton | None) -> dict:
    """A checkpoint's info (its dict without the weights) after the format and skeleton checks."""
    if info.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} has format {info.get('format')}, this code reads format {FORMAT}")
    trained_on = Skeleton.from_dict(info["skeleton"])
    if skeleton is not None:
        problem = skeleton_mismatch(skeleton, trained_on)
        if problem:
            raise CheckpointError(
                f"no blender model for this skeleton yet: {path} was trained on another skeleton ({problem}); "
                "`storymotion train blender` trains one on this database (--quick: a first one in a minute)")
    return info
