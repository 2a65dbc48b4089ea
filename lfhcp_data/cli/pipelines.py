"""``pipelines``: the pipelines shipped with the package, listed or printed to copy and edit."""

from __future__ import annotations

from typing import Annotated

import typer

from lfhcp_data.cli.options import command
from lfhcp_data.config.pipeline import load_pipeline, pipeline_names, pipeline_text

app = typer.Typer()


@app.command()
@command
def pipelines(
    name: Annotated[
        str | None,
        typer.Argument(
            help="A pipeline to print as TOML (e.g. paper); without it, list them.", show_default=False
        ),
    ] = None,
) -> None:
    """List the shipped pipelines, or print one to copy and edit: lfhcp-data pipelines paper > mine.toml.

    The list shows each pipeline's first comment line.
    """
    if name is not None:
        load_pipeline(name)  # refuses an unknown name, and a file that does not validate
        typer.echo(pipeline_text(name)[0], nl=False)
        return
    for known in pipeline_names():
        first = next(
            (
                line.lstrip("# ").strip()
                for line in pipeline_text(known)[0].splitlines()
                if line.startswith("#")
            ),
            "",
        )
        typer.echo(f"{known:12s} {first}")
