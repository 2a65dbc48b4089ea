"""Stage ``ingest``: read one or more odometry recordings into one typed 50 Hz Parquet table."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa

from ..config.ingest import IngestConfig
from ..errors import InputError
from ..sources import read_source
from ..sources.odometry import ODOMETRY_SCHEMA, to_table
from ..store.hashing import sha256_tree
from ..store.run import RunDir
from ..store.tables import write_parquet
from .base import RunOptions, Stage, StageContext, StageResult

ODOMETRY_FILE = "odometry.parquet"
SYNTHETIC = "synthetic"
#: ``odometry.parquet``: the recording number (order of the sources), then the 16 odometry columns.
ODOMETRY_TABLE_SCHEMA = pa.schema(
    [pa.field("recording", pa.int32(), nullable=False, metadata={"unit": "", "description": "index of the source, in the order given"})]
    + list(ODOMETRY_SCHEMA)
)


def source_fingerprint(source: str) -> str:
    """What identifies a source: its content hash, or the word ``synthetic`` (its config is hashed too)."""
    if source == SYNTHETIC:
        return SYNTHETIC
    path = Path(source)
    if not path.exists():
        raise InputError(source, "SOURCE", "no such file or folder", "give a pickle, Parquet, CSV, ROS bag, or 'synthetic'")
    return sha256_tree(path)


class IngestStage(Stage):
    """Sources -> ``odometry.parquet`` (column ``recording`` + the 16 odometry columns)."""

    name = "ingest"
    code_version = "1"
    upstream = ()

    def sources(self, run: RunDir, options: RunOptions) -> tuple[str, ...]:
        """The sources to read: those given, else the ones this run was built from, else synthetic."""
        if options.sources:
            return options.sources
        manifest = run.manifest(self.name)
        if manifest is not None:
            return tuple(s["source"] for s in manifest.extra["sources"])
        return (SYNTHETIC,)

    def input_fingerprints(self, run: RunDir, upstream_fingerprints: dict[str, str], options: RunOptions) -> dict[str, str]:
        manifest = run.manifest(self.name)
        if not options.sources and manifest is not None:
            return dict(manifest.inputs)  # the run's recorded sources, without re-hashing them
        return {f"source{i}": source_fingerprint(s) for i, s in enumerate(self.sources(run, options))}

    def run(self, ctx: StageContext) -> StageResult:
        config: IngestConfig = ctx.config  # type: ignore[assignment]
        tables, described = [], []
        for i, source in enumerate(self.sources(ctx.run, ctx.options)):
            odom = read_source(source, config)
            table = to_table(odom)
            tables.append(table.add_column(0, "recording", pa.array([i] * table.num_rows, pa.int32())))
            described.append({
                "source": source,
                "sha256": ctx.inputs[f"source{i}"],  # hashed once, when the run was planned
                "rows": table.num_rows,
                "duration_s": float(odom.t[-1] - odom.t[0]),
            })
        table = pa.concat_tables(tables).cast(ODOMETRY_TABLE_SCHEMA)
        write_parquet(table, ctx.out / ODOMETRY_FILE)
        return StageResult(rows={"odometry": table.num_rows}, counts={"recordings": len(tables)}, extra={"sources": described})
