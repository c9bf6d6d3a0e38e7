"""Commands of the blender part: `train blender`, `eval blend`, `bench blend`, `service blender`."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from motiondb.database import MotionDatabase
    from services.blender.domain import Blender
    from services.blender.settings import BlenderSettings
    from storymotion.cli import Groups

log = logging.getLogger("storymotion.blender")


def _load(load_model: bool = True, db: MotionDatabase | None = None, **settings_values: object) -> Blender:
    """A Blender on the settings' database (or `db`, already open), settings_values overriding."""
    from motiondb import open_database
    from services.blender.domain import load_blender
    from services.blender.settings import BlenderSettings

    settings = BlenderSettings.model_validate({"blender_load_model": load_model, **settings_values})
    return load_blender(db if db is not None else open_database(settings.db_dir), settings)


def _default_checkpoint_dir(db: MotionDatabase, settings: BlenderSettings) -> Path:
    """The shipped checkpoint folder when its model is for this skeleton (or there is none);
    else `<database>/blender/`, so a model of the user's rig never replaces the shipped one."""
    from services.blender.domain import CheckpointError
    from services.blender.domain.checkpoint import load_checkpoint

    shipped = Path(settings.blender_checkpoint_dir)
    if not (shipped / "pmt.pt").exists():
        return shipped
    try:
        load_checkpoint(shipped / "pmt.pt", db.skeleton)
    except CheckpointError:
        return Path(db.path) / "blender"
    return shipped


SPLIT_ROLES = {
    "heldout": "validation + test + unseen_styles: the recipe of the committed checkpoints was chosen on these "
               "windows, so this table is tuning data; frozen test figures are in bench/RESULTS.md",
    "validation": "the split tuning decisions are made on",
    "test": "frozen: no tuning decision looked at it",
    "unseen_styles": "styles the training never saw; reported, not tuned on",
}


def card_document(blender: Blender, table: dict, split: str = "heldout") -> dict:
    """checkpoints/card.json: the weights' licence and attribution (those of the motion data they
    were trained on, the blender's database), every checkpoint's config and training, the table
    and which split it was measured on (and what that split is for)."""
    from services.blender.domain.checkpoint import weights_licence

    info = {k: v for k, v in blender.checkpoint_info.items() if k != "file"}
    return {**weights_licence(blender.db.meta), "checkpoints": info.get("variants", {}),
            "split": {"name": split, "role": SPLIT_ROLES.get(split, "a folder of BVH files (--data)")},
            "validation": table}


def register(cli: typer.Typer, groups: Groups) -> None:
    @groups.train.command("blender")
    def train_blender(
        max_minutes: Annotated[float, typer.Option(help="Wall-clock budget for all variants, minutes.")] = 56.0,
        pmt_share: Annotated[
            float, typer.Option(help="Share of the budget for the main model; it fixes the step count.")
        ] = 0.52,
        variants: Annotated[
            str, typer.Option(help="Comma-separated, in order: pmt, no_pg, no_pg_no_dam.")
        ] = "pmt,no_pg,no_pg_no_dam",
        steps: Annotated[int, typer.Option(help="Fixed optimiser steps per variant (0 = use the time budget).")] = 0,
        batch_size: int = 32,
        d_model: Annotated[int | None, typer.Option(help="Model width (default: the shipped model's).")] = None,
        nlayers: Annotated[int | None, typer.Option(help="Transformer layers (default: the shipped model's).")] = None,
        nheads: Annotated[int | None, typer.Option(help="Attention heads (default: the shipped model's).")] = None,
        d_ff: Annotated[int | None, typer.Option(help="Feed-forward width (default: the shipped model's).")] = None,
        lr: float = 5e-4,
        iteration_weighting: Annotated[
            str, typer.Option(help="Loss over the r iterations: final (default), increasing or mean.")
        ] = "final",
        threads: Annotated[int, typer.Option(help="Torch threads; 1 is fastest on a shared 2-core machine.")] = 1,
        seed: int = 0,
        mirror: Annotated[
            float, typer.Option(help="Share of training windows taken from the takes mirrored left to right.")
        ] = 0.0,
        speed: Annotated[
            str, typer.Option(help="Training windows played at speeds drawn from MIN:MAX (1:1 = as captured).")
        ] = "1:1",
        init: Annotated[
            Path | None,
            typer.Option(help="Fine-tune: start from this checkpoint (its architecture and input statistics)."),
        ] = None,
        out_dir: Annotated[
            Path | None, typer.Option(help="Checkpoint folder (default: services/blender/checkpoints).")
        ] = None,
        log_file: Annotated[Path, typer.Option(help="JSON-lines training log.")] = Path(".cache/blender-train.log"),
        quick: Annotated[bool, typer.Option(
            help="A small model of the main variant in about a minute (tests, a first model for a new skeleton).",
        )] = False,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    ) -> None:
        """Train the Progressive Mask Transformer and its two ablations on the database (any
        skeleton: a model for another skeleton than the shipped one goes to <database>/blender/,
        where the blender finds it)."""
        from motiondb import open_database
        from services.blender.settings import BlenderSettings
        from services.blender.training.train import TrainConfig, train_variants

        if quick:
            max_minutes, pmt_share, variants, steps = min(max_minutes, 1.0), 1.0, "pmt", steps or 40
            batch_size, d_model, nlayers, nheads, d_ff = min(batch_size, 8), 32, 1, 2, 64
        try:
            speed_min, speed_max = (float(v) for v in speed.split(":"))
        except ValueError:
            raise typer.BadParameter(f"expected MIN:MAX, e.g. 0.8:1.25, got {speed!r}", param_hint="--speed") from None
        shipped = TrainConfig()  # its architecture is the shipped model's
        try:
            base = TrainConfig(
                batch_size=batch_size, lr=lr, d_model=shipped.d_model if d_model is None else d_model,
                nlayers=shipped.nlayers if nlayers is None else nlayers,
                nheads=shipped.nheads if nheads is None else nheads, d_ff=shipped.d_ff if d_ff is None else d_ff,
                threads=threads, seed=seed, steps=steps or None, iteration_weighting=iteration_weighting,
                mirror=mirror, speed_min=speed_min, speed_max=speed_max, init=str(init) if init else None,
            )  # fmt: skip
        except ValueError as exc:
            hint = "--mirror" if "mirror" in str(exc) else "--speed" if "speed" in str(exc) else "--iteration-weighting"
            raise typer.BadParameter(str(exc), param_hint=hint) from None
        settings = BlenderSettings()
        db = open_database(settings.db_dir)
        out_dir = out_dir or _default_checkpoint_dir(db, settings)
        log_file.parent.mkdir(parents=True, exist_ok=True)
        names = [v.strip() for v in variants.split(",") if v.strip()]
        try:
            results = train_variants(db, base, out_dir, max_minutes, pmt_share, names, log_file)
        except ValueError as exc:
            if not str(exc).startswith("init checkpoint"):
                raise
            raise typer.BadParameter(str(exc), param_hint="--init") from None
        summary = {
            k: {"steps": v["steps"], "train_seconds": v["train_seconds"], "quick_validation": v["quick_validation"],
                "checkpoint_dir": str(out_dir)}
            for k, v in results.items()
        }
        typer.echo(json.dumps(summary) if as_json else json.dumps(summary, indent=2))

    @groups.eval.command("blend")
    def eval_blend(
        data: Annotated[
            Path | None,
            typer.Option(help="Folder of BVH files of the database's skeleton (default: validation split)."),
        ] = None,
        split: Annotated[
            str,
            typer.Option(
                help="Held-out clips (without --data): heldout (all), validation (tune), test (frozen), unseen_styles."
            ),
        ] = "heldout",
        per_length: Annotated[int, typer.Option(help="Windows per transition length.")] = 256,
        methods: Annotated[str, typer.Option(help="Comma-separated methods (default: all loaded).")] = "",
        seed: int = 0,
        card: Annotated[
            bool, typer.Option(help="Also write the table and the checkpoint configs to <checkpoint folder>/card.json.")
        ] = False,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    ) -> None:
        """The paper's blending table: L2P, L2Q, foot sliding, peak jerk, area under the jerk and
        seam jerk at 5..70 frames for every method, and the ground truth's."""
        from motiondb.splits import HELDOUT_SPLITS
        from services.blender.training.evaluate import evaluate_blend, summarise

        if split != "heldout" and split not in HELDOUT_SPLITS:
            raise typer.BadParameter(f"choose heldout or one of {', '.join(HELDOUT_SPLITS)}", param_hint="--split")
        blender = _load()
        chosen = [m.strip() for m in methods.split(",") if m.strip()] or None
        table = evaluate_blend(blender, data, per_length=per_length, seed=seed, methods=chosen, split=split)
        table["_summary"] = summarise(table)
        if card:
            folder = Path(blender.settings.blender_checkpoint_dir)
            doc = card_document(blender, table, "data" if data else split)
            (folder / "card.json").write_text(json.dumps(doc, indent=1) + "\n")
            log.info("wrote %s", folder / "card.json")
        typer.echo(json.dumps(table) if as_json else json.dumps(table, indent=2))

    @groups.bench.command("blend")
    def bench_blend_cmd(
        threads: Annotated[int, typer.Option(help="Intra-op threads of the runtime.")] = 2,
        repeats: int = 30,
        method: str = "pmt",
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        quick: Annotated[bool, typer.Option(
            "--quick", help="CI's quick mode (make test): 2 repeats, 1 batched, --threads only.")] = False,
    ) -> None:
        """Speed: one 30-frame transition (r = 3, batch 1) and 60 transitions batched.

        The top-level numbers are the serving runtime's (onnx) on --threads (2, as the issue
        asks); "other_threads" repeats them on 1 thread, which is faster on a shared, loaded
        machine (no spin-waits); "torch" is the same two measurements with the torch runtime,
        side by side in this run.
        """
        from bench.bench_blend import bench_blend
        from motiondb import open_database
        from services.blender.settings import BlenderSettings

        other = 1 if threads != 1 else 2
        db = open_database(BlenderSettings().db_dir)

        def measured(runtime: str) -> dict:
            if quick:  # every runtime still runs once; the other thread count is left out
                return bench_blend(_load(db=db, blender_runtime=runtime, blender_threads=threads), 2, method, 1)
            first = bench_blend(_load(db=db, blender_runtime=runtime, blender_threads=threads), repeats, method)
            first["other_threads"] = bench_blend(
                _load(db=db, blender_runtime=runtime, blender_threads=other), repeats, method)
            return first

        out = measured("onnx")
        out["torch"] = measured("torch")
        typer.echo(json.dumps(out) if as_json else json.dumps(out, indent=2))

    @groups.service.command("blender")
    def service_blender(
        host: Annotated[str | None, typer.Option(help="Bind address (else STORYMOTION_BLENDER_HOST).")] = None,
        port: Annotated[int | None, typer.Option(help="Port (else STORYMOTION_BLENDER_PORT).")] = None,
    ) -> None:
        """Run the blender HTTP service (loads the database and checkpoints at start-up)."""
        from runtime.service_auth import run_service
        from services.blender.app import create_app
        from services.blender.settings import BlenderSettings

        settings = BlenderSettings()
        run_service("blender", lambda: create_app(settings), host or settings.blender_host,
                    port or settings.blender_port)
