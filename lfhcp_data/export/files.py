"""Writing an export's files whole (atomically) under their final names, with their size and sha256.

A Parquet file is built in a local temporary (beside it on disk, in a temporary folder for a URL),
hashed there, and renamed or uploaded onto its name, so a killed export leaves every file either
complete or absent. Memory holds one row group at a time (plus, for a URL, the finished file while
it is uploaded).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass

import pyarrow as pa
import pyarrow.parquet as pq

from lfhcp_data.store.atomic import staged_path, write_bytes
from lfhcp_data.store.hashing import sha256_file
from lfhcp_data.store.location import StorePath, make_dirs


@dataclass(frozen=True)
class WrittenFile:
    """One finished file of an export: its path relative to the export's folder, size and sha256."""

    path: str
    bytes: int
    sha256: str


def write_parquet(
    dest: StorePath, rel: str, file_schema: pa.Schema, groups: Iterable[pa.Table], **options: object
) -> WrittenFile:
    """Write ``groups`` as consecutive row groups (one per table) of ``dest/rel``; ``options`` go to ParquetWriter."""
    path = dest / rel
    make_dirs(path.parent)
    with staged_path(path) as tmp:
        with pq.ParquetWriter(tmp, file_schema, **options) as writer:
            for group in groups:
                writer.write_table(group, row_group_size=max(1, group.num_rows))
        written = WrittenFile(rel, tmp.stat().st_size, sha256_file(tmp))
    return written


def write_small(dest: StorePath, rel: str, data: bytes) -> WrittenFile:
    """Atomically write the bytes of a small file (JSON, a card, a small table) to ``dest/rel``."""
    path = dest / rel
    make_dirs(path.parent)
    write_bytes(path, data)
    return WrittenFile(rel, len(data), hashlib.sha256(data).hexdigest())


def parquet_bytes(table: pa.Table, **options: object) -> bytes:
    """A small table as the bytes of one Parquet file (one row group); ``options`` go to write_table."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, **options)
    return sink.getvalue().to_pybytes()
