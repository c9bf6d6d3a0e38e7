"""Commands of the retrieval part: `storymotion train features`, `bench retrieval`, `service retrieval`."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from storymotion.cli import Groups

log = logging.getLogger("storymotion.retrieval")


def _open(db_dir: Path | None):  # noqa: ANN202
    from motiondb.database import DatabaseError, open_database
    from services.retrieval.settings import RetrievalSettings

    settings = RetrievalSettings(db_dir=db_dir) if db_dir else RetrievalSettings()
    try:
        return open_database(settings.db_dir), settings
    except DatabaseError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None


DbOption = Annotated[Path | None, typer.Option("--db", help="Database folder (else STORYMOTION_DB_DIR).")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]


def register(cli: typer.Typer, groups: Groups) -> None:
    @groups.train.command("features")
    def train_features(
        db_dir: DbOption = None,
        epochs: Annotated[int, typer.Option(help="Autoencoder epochs.")] = 6,
        as_json: JsonOption = False,
    ) -> None:
        """Train the matching-feature autoencoder and rebuild the retrieval artifacts."""
        import torch

        from runtime.text_encoder import load_text_model
        from services.retrieval.domain.artifacts import build_artifacts

        db, settings = _open(db_dir)
        torch.set_num_threads(settings.retrieval_threads)
        manifest = build_artifacts(db, settings.artifacts_dir(), load_text_model(), epochs=epochs, retrain=True)
        summary = {
            "db_version": db.version,
            "path": str(settings.artifacts_dir()),
            "autoencoder": manifest["autoencoder"],
            "valid_frames": manifest["valid_frames"],
            "build_seconds": manifest["build_seconds"],
        }
        if as_json:
            typer.echo(json.dumps(summary))
        else:
            last = manifest["autoencoder"]["epochs"][-1]
            typer.echo(
                f"features for database {db.version} at {summary['path']}: autoencoder validation MSE "
                f"{last['validation_mse']:.4f} after {last['epoch']} epochs ({manifest['build_seconds']} s)"
            )

    @groups.bench.command("retrieval")
    def bench_retrieval(
        db_dir: DbOption = None,
        queries: Annotated[int, typer.Option(help="Picks to time.")] = 400,
        as_json: JsonOption = False,
        quick: Annotated[bool, typer.Option(
            "--quick", help="CI's quick mode (make test): 20 picks, 3 brute-force.")] = False,
    ) -> None:
        """One pick's latency over the full database: FAISS against brute-force numpy."""
        from bench.bench_retrieval import run
        from services.retrieval.domain import load_matcher

        db, settings = _open(db_dir)
        result = run(load_matcher(db, settings), queries=20 if quick else queries,
                     **({"bruteforce_queries": 3} if quick else {}))
        if as_json:
            typer.echo(json.dumps(result))
            return
        typer.echo(
            f"one pick: median {result['median_ms']} ms, p99 {result['p99_ms']} ms over {result['frames']} frames; "
            f"brute force {result['bruteforce_median_ms']} ms ({result['speedup']}x)"
        )

    @groups.service.command("retrieval")
    def service_retrieval(
        host: Annotated[str | None, typer.Option(help="Bind address (else STORYMOTION_RETRIEVAL_HOST).")] = None,
        port: Annotated[int | None, typer.Option(help="Port (else STORYMOTION_RETRIEVAL_PORT).")] = None,
    ) -> None:
        """Run the retrieval service over HTTP (ready once the indexes are loaded)."""
        from runtime.service_auth import run_service
        from services.retrieval.app import create_app
        from services.retrieval.settings import RetrievalSettings

        settings = RetrievalSettings()
        run_service("retrieval", lambda: create_app(settings), host or settings.retrieval_host,
                    port or settings.retrieval_port)
