"""``export`` (a published dataset as LeRobot v3.0 or Hugging Face Parquet) and ``view`` (a local page)."""

from __future__ import annotations

from typing import Annotated

import typer

from lfhcp_data.cli.options import Storage, command, console, key_values
from lfhcp_data.export import export_dataset
from lfhcp_data.view import run_viewer

app = typer.Typer()

DatasetArg = Annotated[
    str, typer.Argument(help="A published version: folder or fsspec URL (e.g. s3://bucket/prefix/1.0.0).")
]


@app.command()
@command
def export(
    dataset: DatasetArg,
    *,
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            help="lerobot: a LeRobot v3.0 dataset; hf: Parquet files for Hugging Face datasets; "
            "or another registered format (entry-point group lfhcp_data.exporters), or an import path package.module:FORMAT.",
        ),
    ],
    to: Annotated[
        str,
        typer.Option(
            "--to",
            help="Destination folder or fsspec URL (empty, or an interrupted export of the same dataset).",
        ),
    ],
    option: Annotated[
        list[str] | None,
        typer.Option(
            "--option",
            help="KEY=VALUE, an option of the format (values read as JSON when they parse), "
            "e.g. --option obstacles=false (repeatable).",
        ),
    ] = None,
    storage: Storage,
) -> None:
    """Export DATASET to another ecosystem's format, streaming chunk by chunk; an interrupted export resumes.

    The formats' options: lerobot data_files_size_in_mb, chunks_size, obstacles; hf row_group_mb,
    row_groups_per_file, obstacles (obstacles=false leaves the obstacle tracks out).
    """
    storage.configure(dataset, to)
    summary = export_dataset(dataset, fmt, to, console=console, options=key_values(option, "--option"))
    verb = {
        "exported": "exported",
        "resumed": "resumed and finished",
        "unchanged": "already exported, nothing to do",
    }[summary.status]
    splits = ", ".join(f"{name} {stop - start:,}" for name, (start, stop) in summary.splits.items())
    console.print(
        f"[green]✓[/] {summary.dest}: {verb}: {summary.episodes:,} episodes, {summary.frames:,} frames ({splits}), "
        f"{summary.files} files",
        soft_wrap=True,
        highlight=False,
    )


@app.command()
@command
def view(
    dataset: DatasetArg,
    *,
    port: Annotated[
        int, typer.Option("--port", min=0, max=65535, help="Port on 127.0.0.1 (0: any free one).")
    ] = 8765,
    storage: Storage,
) -> None:
    """Serve a local page (127.0.0.1 only, works offline) to scrub through DATASET's sequences.

    Ctrl-C stops it.
    """
    storage.configure(dataset)
    run_viewer(dataset, port=port, console=console)
