"""The ``lfhcp-data`` command line: a thin Typer layer over the stages, the store and the datasets.

One module per command group, each a ``typer.Typer()`` merged here with ``add_typer``; the options
several commands share are declared once in :mod:`.options`.
"""

from __future__ import annotations

from typing import Annotated

import typer

from .. import version as _version_module
from . import coverage, dataset, evaluate, export, pipelines, planner, run, schemas, status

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
        typer.echo(f"lfhcp-data {_version_module.__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")] = False,
) -> None:
    """lfhcp-data: Learning from Hallucinating Critical Points, as a resumable, versioned pipeline."""


for group in (run, status, coverage, dataset, export, planner, evaluate, pipelines, schemas):
    app.add_typer(group.app)


def main() -> None:
    """Console-script entry point."""
    app()
