"""Stage ``ingest``: read one or more odometry recordings into one typed 50 Hz Parquet table."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.layout import INGEST, ODOMETRY_TABLE
from lfhcp_data.sources import SOURCES, read_source, source_format
from lfhcp_data.sources.odometry import ODOMETRY_SCHEMA, to_table
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.store.code_identity import code_identity
from lfhcp_data.store.hashing import fingerprint, sha256_tree
from lfhcp_data.store.run import RunDir
from lfhcp_data.store.tables import write_parquet

if TYPE_CHECKING:
    from lfhcp_data.stages.options import RunOptions
    from lfhcp_data.store.manifest import StageManifest

SYNTHETIC = "synthetic"
#: ``odometry.parquet``: the recording number (order of the sources), then the 16 odometry columns.
ODOMETRY_TABLE_SCHEMA = pa.schema(
    [
        pa.field(
            "recording",
            pa.int32(),
            nullable=False,
            metadata={"unit": "", "description": "index of the source, in the order given"},
        )
    ]
    + list(ODOMETRY_SCHEMA)
)


def source_fingerprint(source: str) -> str:
    """What identifies a source: its content hash, or the word ``synthetic`` (its config is hashed too)."""
    if source == SYNTHETIC:
        return SYNTHETIC
    path = Path(source)
    if not path.exists():
        raise InputError(
            source, "SOURCE", "no such file or folder", "give a pickle, Parquet, CSV, ROS bag, or 'synthetic'"
        )
    return sha256_tree(path)


def source_stat(source: str) -> dict[str, int]:
    """Size (bytes) and newest modification time (ns) of a source's files; empty for synthetic or a missing source."""
    path = Path(source)
    if source == SYNTHETIC or not path.exists():
        return {}
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    stats = [p.stat() for p in files]
    return {
        "bytes": sum(st.st_size for st in stats),
        "mtime_ns": max((st.st_mtime_ns for st in stats), default=0),
    }


def recorded_fingerprint(recorded: dict) -> str:
    """The fingerprint of a source a run was built from, as it is now: its recorded hash while its size
    and modification time are unchanged (or it cannot be read any more), else its content hashed again."""
    source = recorded["source"]
    now = source_stat(source)
    if not now or (now.get("bytes"), now.get("mtime_ns")) == (
        recorded.get("bytes"),
        recorded.get("mtime_ns"),
    ):
        return str(recorded["sha256"])
    return source_fingerprint(source)


def format_fingerprint(source: str, config: IngestConfig) -> str | None:
    """What identifies the code that reads ``source``: its format's import path and the identity of
    that format's module (None for synthetic)."""
    name = source_format(source, config)
    if name is None:
        return None
    path = SOURCES.path(name)
    return fingerprint("source-format", code_identity(path.partition(":")[0]).sha256, {"format": path}, {})


class IngestStage(Stage[IngestConfig]):
    """Sources -> ``odometry.parquet`` (column ``recording`` + the 16 odometry columns)."""

    name = INGEST
    upstream = ()

    @staticmethod
    def sources(options: RunOptions, built: StageManifest | None) -> tuple[str, ...]:
        """The sources to read: those given, else the ones the run was built from (``built``: the
        stage's manifest as planned, stale or not), else synthetic."""
        if options.sources:
            return options.sources
        if built is not None:
            return tuple(s["source"] for s in built.extra["sources"])
        return (SYNTHETIC,)

    def input_fingerprints(
        self, run: RunDir, config: IngestConfig, upstream_fingerprints: dict[str, str], options: RunOptions
    ) -> dict[str, str]:
        """Each source's content hash and the code of the format that reads it. A run's recorded sources
        are checked again (re-hashed when their size or modification time changed), so an edited
        recording makes ingest stale, as does a change to a format's code (a plugin's too: its
        module is not in ingest's code identity)."""
        manifest = run.manifest(self.name)
        recorded = manifest.extra["sources"] if not options.sources and manifest is not None else None
        found = {}
        for i, source in enumerate(self.sources(options, manifest)):
            found[f"source{i}"] = (
                recorded_fingerprint(recorded[i]) if recorded else source_fingerprint(source)
            )
            gone = (
                recorded is not None and source != SYNTHETIC and not Path(source).exists()
            )  # kept as recorded, as its hash
            code = (
                recorded[i].get("format_fingerprint")
                if recorded and gone
                else format_fingerprint(source, config)
            )
            if code is not None:
                found[f"format{i}"] = code
        return found

    def run(self, ctx: StageContext[IngestConfig]) -> StageResult:
        config = ctx.config
        tables, described = [], []
        for i, source in enumerate(self.sources(ctx.options, ctx.previous)):
            odom = read_source(source, config)
            table = to_table(odom)
            tables.append(table.add_column(0, "recording", pa.array([i] * table.num_rows, pa.int32())))
            described.append(
                {
                    "source": source,
                    "sha256": ctx.inputs[f"source{i}"],  # hashed once, when the run was planned
                    "format": source_format(source, config),
                    "format_fingerprint": ctx.inputs.get(f"format{i}"),
                    "rows": table.num_rows,
                    "duration_s": float(odom.t[-1] - odom.t[0]),
                    **source_stat(source),  # how a later plan sees, without hashing, that it is unchanged
                }
            )
        table = pa.concat_tables(tables).cast(ODOMETRY_TABLE_SCHEMA)
        write_parquet(table, ctx.out / ODOMETRY_TABLE)
        return StageResult(
            rows={"odometry": table.num_rows},
            counts={"recordings": len(tables)},
            extra={"sources": described},
        )
