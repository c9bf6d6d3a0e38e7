"""`storymotion eval all`: the paper's three sub-tasks end to end, with a report."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer


def register(cli: typer.Typer, groups) -> None:  # noqa: ANN001 - storymotion.cli.Groups
    @groups.eval.command("all")
    def eval_all_command(
        report: Annotated[Path, typer.Option(help="Folder for report.md, plots and results.json.")] = Path("out/eval"),
        quick: Annotated[bool, typer.Option(help="Small sizes (under 2 minutes), as the tests use.")] = False,
        seed: Annotated[int, typer.Option(help="Seed of start poses, stories and picks.")] = 0,
        data: Annotated[Path | None, typer.Option(help="Folder of BVH + label files as the evaluation set.")] = None,
        method: Annotated[str, typer.Option(help="Blend method of the pipeline runs.")] = "pmt",
        as_json: Annotated[bool, typer.Option("--json", help="Print the results as one JSON object.")] = False,
    ) -> None:
        """Trajectory following, temporal action composition and motion blending, with a report."""
        from evaluation.runner import eval_all

        if data is not None and not data.is_dir():
            typer.echo(f"error: --data {data} is not a folder", err=True)
            raise typer.Exit(2)
        try:
            results = eval_all(report, quick=quick, seed=seed, data_dir=data, method=method)
        except ValueError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        if as_json:
            typer.echo(
                json.dumps(
                    {k: v for k, v in results.items() if k != "composition"}
                    | {"composition": results["composition"]["summary"]}
                )
            )
        else:
            typer.echo(f"report written to {results['report']}")
