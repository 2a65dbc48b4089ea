"""Parquet I/O with atomic replacement and readable errors, on disk or behind a URL."""

from __future__ import annotations

from collections.abc import Iterable

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from lfhcp_data.errors import InputError
from lfhcp_data.store.atomic import staged_path
from lfhcp_data.store.location import StorePath

#: What opening a path that is no file raises (no existence check first: on an object store that is one more request).
NOT_A_FILE = (FileNotFoundError, IsADirectoryError, NotADirectoryError)


def _missing(path: StorePath) -> InputError:
    return InputError(str(path), "file", "missing", "re-run the stage that writes it (lfhcp-data generate)")


def described_field(
    name: str, kind: pa.DataType, description: str, unit: str | None = None, nullable: bool = False
) -> pa.Field:
    """A Parquet schema field whose metadata says what it holds (and its unit, when it has one)."""
    return pa.field(
        name,
        kind,
        nullable=nullable,
        metadata={"description": description, **({"unit": unit} if unit else {})},
    )


def write_parquet(table: pa.Table, path: StorePath) -> None:
    """Write ``table`` to ``path`` atomically (zstd-compressed, deterministic bytes for equal tables)."""
    with staged_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", write_statistics=True, store_schema=True)


def read_parquet(path: StorePath, columns: list[str] | None = None) -> pa.Table:
    """Read a Parquet table, turning a missing or corrupt file into an InputError naming it."""
    try:
        with path.open("rb") as f:
            return pq.read_table(f, columns=columns)
    except NOT_A_FILE:
        raise _missing(path) from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(
            str(path), "file", f"unreadable Parquet ({exc})", "delete it and re-run the stage"
        ) from None


def write_parquet_stream(
    tables: Iterable[pa.Table], schema: pa.Schema, path: StorePath, row_group_rows: int
) -> int:
    """Write the concatenation of ``tables`` to ``path`` atomically in row groups of exactly
    ``row_group_rows`` rows (the last may be short), holding one group in memory; returns the rows.

    Fixed groups make the bytes independent of how the rows arrived (the tasks' split) and let a
    reader of one id range (:func:`read_parquet_range`) fetch only the groups that hold it.
    """
    rows, pending, held = 0, [], 0
    with (
        staged_path(path) as tmp,
        pq.ParquetWriter(tmp, schema, compression="zstd", write_statistics=True, store_schema=True) as writer,
    ):
        for table in tables:
            pending.append(table.cast(schema))
            held += table.num_rows
            while held >= row_group_rows:
                joined = pa.concat_tables(pending)
                writer.write_table(joined.slice(0, row_group_rows), row_group_size=row_group_rows)
                pending, held = [joined.slice(row_group_rows)], held - row_group_rows
                rows += row_group_rows
        if held or not rows:
            writer.write_table(
                pa.concat_tables(pending) if pending else schema.empty_table(), row_group_size=max(held, 1)
            )
            rows += held
    return rows


def read_parquet_range(
    path: StorePath, column: str, lo: int, hi: int, columns: list[str] | None = None
) -> pa.Table:
    """The rows of a Parquet table whose integer ``column`` lies in ``[lo, hi]``, reading only the
    row groups whose statistics say they may hold some (the file must be sorted by ``column``)."""
    try:
        with path.open("rb") as f:
            parquet = pq.ParquetFile(f)
            index = parquet.schema_arrow.get_field_index(column)
            groups = []
            for g in range(parquet.num_row_groups):
                stats = parquet.metadata.row_group(g).column(index).statistics
                if stats is None or not stats.has_min_max or (stats.min <= hi and stats.max >= lo):
                    groups.append(g)
            wanted = None if columns is None else list(dict.fromkeys([*columns, column]))
            table = (
                parquet.read_row_groups(groups, columns=wanted)
                if groups
                else parquet.schema_arrow.empty_table()
            )
    except NOT_A_FILE:
        raise _missing(path) from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(
            str(path), "file", f"unreadable Parquet ({exc})", "delete it and re-run the stage"
        ) from None
    values = table.column(column)
    table = table.filter(pc.and_(pc.greater_equal(values, lo), pc.less_equal(values, hi)))
    return table if columns is None else table.select(columns)
