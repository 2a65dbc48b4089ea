"""The ``lfhcp-data`` command line: a thin Typer layer over the stages and the store."""

from __future__ import annotations

import os

# Idle OpenMP threads spin on the other cores by default; on a small or shared machine they take
# the cores torch's training steps need and slow them down badly. Set before torch is first imported
# below.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from typing import Annotated  # noqa: E402

import typer

from ..version import __version__
from . import coverage, dataset, run, schemas, status

app = typer.Typer(
    name="lfhcp-data",
    help="Turn robot odometry into versioned LfH-CP training datasets for dynamic-obstacle planners.",
    no_args_is_help=True,
    rich_markup_mode="rich",
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"lfhcp-data {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")] = False,
) -> None:
    """lfhcp-data: Learning from Hallucinating Critical Points, as a resumable, versioned pipeline."""


run.register(app)
coverage.register(app)
dataset.register(app)
status.register(app)
schemas.register(app)


def main() -> None:
    """Console-script entry point."""
    app()
