"""The one `storymotion` command.

Command groups are created here; each part of the product registers its own commands from
its module in `storymotion.commands` so that no two teams edit the same file. A command with
`--json` prints exactly one JSON object on stdout; logs and progress go to stderr.
"""

from __future__ import annotations

import importlib
import logging
import sys
from dataclasses import dataclass

import typer

# Modules that own commands, one per part of the product. Each defines `register(cli, groups)`.
COMMAND_MODULES = (
    "storymotion.commands.db",
    "storymotion.commands.scheduler",
    "storymotion.commands.retrieval",
    "storymotion.commands.blender",
    "storymotion.commands.gateway",
    "storymotion.commands.jobs",
    "storymotion.commands.evaluation",
)


@dataclass(frozen=True)
class Groups:
    """Sub-command groups shared by several parts (`storymotion train features`, ...)."""

    db: typer.Typer
    train: typer.Typer
    eval: typer.Typer
    bench: typer.Typer
    service: typer.Typer


def build_cli() -> typer.Typer:
    cli = typer.Typer(
        name="storymotion",
        help="Turn a long written story into long, controllable 3D character animation.",
        no_args_is_help=True,
        add_completion=False,
    )
    groups = Groups(
        db=typer.Typer(help="Build and inspect the motion database.", no_args_is_help=True),
        train=typer.Typer(help="Train the learned models.", no_args_is_help=True),
        eval=typer.Typer(help="Evaluate against the paper's protocols.", no_args_is_help=True),
        bench=typer.Typer(help="Speed benchmarks (print JSON).", no_args_is_help=True),
        service=typer.Typer(help="Run one service as an HTTP server.", no_args_is_help=True),
    )
    for name, group in vars(groups).items():
        cli.add_typer(group, name=name)
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(cli, groups)
    return cli


def main() -> None:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    build_cli()()


if __name__ == "__main__":
    main()
