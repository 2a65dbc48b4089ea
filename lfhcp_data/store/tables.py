"""Parquet I/O with atomic replacement and readable errors."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputError
from .atomic import staged_path


def write_parquet(table: pa.Table, path: Path) -> None:
    """Write ``table`` to ``path`` atomically (zstd-compressed, deterministic bytes for equal tables)."""
    with staged_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", write_statistics=True, store_schema=True)


def read_parquet(path: Path, columns: list[str] | None = None) -> pa.Table:
    """Read a Parquet table, turning a missing or corrupt file into an InputError naming it."""
    if not path.is_file():
        raise InputError(str(path), "file", "missing", "re-run the stage that writes it (lfhcp-data generate)")
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(str(path), "file", f"unreadable Parquet ({exc})", "delete it and re-run the stage") from None
