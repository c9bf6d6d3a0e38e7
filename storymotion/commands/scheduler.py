"""Commands of the scheduler part (registered into the `storymotion` CLI)."""

from __future__ import annotations

import typer


def register(cli: typer.Typer, groups) -> None:  # noqa: ANN001 - Groups, see storymotion.cli
    """No commands yet."""
