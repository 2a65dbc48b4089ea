"""``publish``, ``verify`` and ``inspect``: published dataset versions (format v1) from the command line."""

from __future__ import annotations

import json
import shlex
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from lfhcp_data.cli.options import JsonOpt, RunStore, Storage, command, console, redacted
from lfhcp_data.dataset.info import SPLITS, SplitDefaults
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.dataset.verify import verify_dataset
from lfhcp_data.errors import InputError

app = typer.Typer()

DestArg = Annotated[
    str, typer.Argument(help="A published version: folder or fsspec URL (e.g. s3://bucket/prefix/1.0.0).")
]


def parse_splits(text: str | None, seed: int | None) -> SplitDefaults:
    """Split defaults from ``--splits 0.8,0.1,0.1`` and ``--split-seed``."""
    values: dict[str, Any] = {}
    if text is not None:
        try:
            parts = [float(p) for p in text.split(",")]
        except ValueError:
            parts = []
        if len(parts) != len(SPLITS):
            raise InputError(
                "--splits", text, "needs three numbers: train, val, test", "write e.g. --splits 0.8,0.1,0.1"
            )
        values["fractions"] = dict(zip(SPLITS, parts))
    if seed is not None:
        values["seed"] = seed
    try:
        return SplitDefaults.model_validate(values)
    except ValueError as exc:
        raise InputError(
            "--splits", text or "", str(exc).splitlines()[-1], "give non-negative fractions summing to 1"
        ) from None


@app.command()
@command
def publish(
    *,
    to: Annotated[
        str, typer.Option("--to", help="Folder or fsspec URL; version X.Y.Z is written to DEST/X.Y.Z/.")
    ],
    version: Annotated[
        str, typer.Option("--version", help="Dataset version, semver X.Y.Z; immutable once published.")
    ],
    licence: Annotated[
        str | None,
        typer.Option("--licence", help="Licence of the data (default: config's licence, else CC-BY-4.0)."),
    ] = None,
    splits: Annotated[
        str | None, typer.Option("--splits", help="Default train,val,test fractions, e.g. 0.8,0.1,0.1.")
    ] = None,
    split_seed: Annotated[int | None, typer.Option("--split-seed", help="Default seed of the split.")] = None,
    store: RunStore,
) -> None:
    """Publish a run's render output as DEST/X.Y.Z/: data, manifest, card, report; dataset.json last."""
    words = ["lfhcp-data", "publish", "--run", store.run, "--to", to, "--version", version]
    for flag, value in (("--licence", licence), ("--splits", splits), ("--split-seed", split_seed)):
        if value is not None:
            words += [flag, str(value)]
    words += [f"--storage-option={key}={value}" for key, value in store.storage_options.items()]
    store.configure(to)
    result = publish_run(
        store.run_dir(),
        to,
        version,
        licence=licence,
        splits=parse_splits(splits, split_seed),
        command=shlex.join(redacted(words)),
        console=console,
    )
    c = result.info.counts
    if result.status == "unchanged":
        console.print(
            f"[green]✓[/] {result.url}: already published with this content ({result.info.fingerprint[:12]}), nothing to do",
            soft_wrap=True,
        )
    else:
        console.print(
            f"[green]✓[/] published {result.url}: {c.sequences:,} sequences, {c.scans:,} scans, fingerprint {result.info.fingerprint[:12]}",
            soft_wrap=True,
        )


@app.command()
@command
def verify(
    dest: DestArg,
    *,
    quick: Annotated[
        bool, typer.Option("--quick", help="Check sizes and metadata only, not sha256.")
    ] = False,
    storage: Storage,
) -> None:
    """Check every file of a published version, a run's render folder or a planner folder against its manifest.

    Exits 1, naming each problem, if any file is missing, changed or unsafe to read.
    """
    storage.configure(dest)
    report = verify_dataset(dest, quick=quick, console=console)
    out = Console(soft_wrap=True)
    mode = "sizes and metadata" if quick else "sha256, sizes and metadata"
    if report.ok:
        out.print(
            f"[green]✓ intact[/] {report.url} ({report.kind}): {report.files} files, {report.bytes / 1e6:,.1f} MB, {mode} checked",
            soft_wrap=True,
        )
        return
    for p in report.problems:
        out.print(f"[red]✗[/] {p.file}: {p.problem}", highlight=False, soft_wrap=True)
    out.print(
        f"[bold red]{len(report.problems)} problem(s)[/] in {report.url} ({mode} checked)", soft_wrap=True
    )
    raise typer.Exit(1)


@app.command()
@command
def inspect(dest: DestArg, *, as_json: JsonOpt = False, storage: Storage) -> None:
    """Summarise a published version: version, format, counts, shapes, bytes, DCS, lineage, command."""
    storage.configure(dest)
    dataset = open_dataset(dest)
    info, rows = dataset.info, dataset.manifest()
    stored = sum(r.bytes for r in rows)
    raw = sum(_nbytes(a.dtype, a.shape) for a in info.arrays.values())
    if as_json:
        typer.echo(
            json.dumps(
                {
                    **info.model_dump(mode="json"),
                    "files": len(rows),
                    "bytes": stored,
                    "array_bytes_uncompressed": raw,
                },
                indent=2,
            )
        )
        return
    out = Console(soft_wrap=True)
    c = info.counts
    out.print(
        f"[bold]{dataset.url}[/]  version [bold]{info.version}[/]  format {info.format}  licence {info.licence}"
    )
    out.print(
        f"fingerprint {info.fingerprint}  published {info.created_at:%Y-%m-%d %H:%M} UTC by lfhcp-data {info.package_version}"
    )
    out.print(
        f"{c.sequences:,} sequences from {c.windows:,} windows ({c.critical_sequences:,} critical, {c.open_space_sequences:,} open-space), "
        f"{c.scans:,} scans, {c.critical_obstacles:,} critical and {c.random_obstacles:,} random obstacles"
    )
    out.print(
        f"{len(rows)} files, {stored / 1e6:,.1f} MB stored ({raw / max(stored, 1):.1f}x smaller than the raw arrays)"
    )
    arrays = Table(title="dataset.zarr")
    for col in ("array", "dtype", "shape", "chunk", "shard"):
        arrays.add_column(col)
    for name, a in info.arrays.items():
        arrays.add_row(name, a.dtype, str(tuple(a.shape)), str(a.chunks[0]), str(a.shards[0]))
    out.print(arrays)
    if info.dcs is not None:
        dcs = Table(title="coverage (DCS %)")
        dcs.add_column("components")
        dcs.add_column("DCS", justify="right")
        for s in info.dcs.subsets:
            dcs.add_row(", ".join(s.components), f"{s.dcs:.2f}")
        out.print(dcs)
    lineage = Table(title="lineage")
    for col in ("stage", "code", "fingerprint"):
        lineage.add_column(col)
    for name, stage in info.lineage.items():
        lineage.add_row(name, stage.code_version[:16], stage.fingerprint[:16])
    out.print(lineage)
    out.print(f"command: {info.command}", highlight=False)


def _nbytes(dtype: str, shape: list[int]) -> int:
    return int(np.dtype(dtype).itemsize * np.prod(shape, dtype=np.int64))
