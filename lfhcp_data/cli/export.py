"""``export`` (a published dataset as LeRobot v3.0 or Hugging Face Parquet) and ``view`` (a local page)."""

from __future__ import annotations

from typing import Annotated, Literal

import typer

from ..export import HfOptions, LeRobotOptions, export_dataset
from ..view import run_viewer
from .options import Storage, command, console

app = typer.Typer()

DatasetArg = Annotated[str, typer.Argument(help="A published version: folder or fsspec URL (e.g. s3://bucket/prefix/1.0.0).")]


@app.command()
@command
def export(
    dataset: DatasetArg,
    *,
    fmt: Annotated[Literal["lerobot", "hf"], typer.Option("--format", help="lerobot: a LeRobot v3.0 dataset; hf: Parquet files for Hugging Face datasets.")],
    to: Annotated[str, typer.Option("--to", help="Destination folder or fsspec URL (empty, or an interrupted export of the same dataset).")],
    obstacles: Annotated[bool, typer.Option("--obstacles/--no-obstacles", help="Include the obstacle tracks as features.")] = True,
    storage: Storage,
) -> None:
    """Export DATASET to another ecosystem's format, streaming chunk by chunk; an interrupted export resumes."""
    storage.configure(dataset, to)
    options = LeRobotOptions(obstacles=obstacles) if fmt == "lerobot" else HfOptions(obstacles=obstacles)
    summary = export_dataset(dataset, fmt, to, console=console, options=options)
    verb = {"exported": "exported", "resumed": "resumed and finished", "unchanged": "already exported, nothing to do"}[summary.status]
    splits = ", ".join(f"{name} {stop - start:,}" for name, (start, stop) in summary.splits.items())
    console.print(f"[green]✓[/] {summary.dest}: {verb}: {summary.episodes:,} episodes, {summary.frames:,} frames ({splits}), "
                  f"{summary.files} files", soft_wrap=True, highlight=False)


@app.command()
@command
def view(dataset: DatasetArg, *, port: Annotated[int, typer.Option("--port", min=0, max=65535, help="Port on 127.0.0.1 (0: any free one).")] = 8765,
         storage: Storage) -> None:
    """Serve a local page (127.0.0.1 only, works offline) to scrub through DATASET's sequences; Ctrl-C stops it."""
    storage.configure(dataset)
    run_viewer(dataset, port=port, console=console)
