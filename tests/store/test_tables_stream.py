"""Streamed Parquet writes in fixed row groups, and id-range reads that fetch only the groups they need."""

from __future__ import annotations

from itertools import pairwise
from uuid import uuid4

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.store.location import list_files, store_path
from lfhcp_data.store.tables import (
    read_parquet,
    read_parquet_range,
    write_parquet_stream,
)

SCHEMA = pa.schema(
    [
        pa.field("id", pa.int64(), nullable=False),
        pa.field("slot", pa.int16(), nullable=False),
        pa.field("x", pa.float64(), nullable=False),
        pa.field("kind", pa.string(), nullable=True),
    ]
)
GROUP = 16


def rows(n: int = 100, seed: int = 0) -> pa.Table:
    """``n`` rows sorted by id, several rows per id (so an id may straddle two row groups)."""
    rng = np.random.default_rng(seed)
    ids = np.sort(rng.integers(0, n // 2, n)).astype(np.int64)
    kinds = [None if i % 7 == 0 else f"k{i % 3}" for i in range(n)]
    return pa.Table.from_pydict(
        {"id": ids, "slot": np.arange(n, dtype=np.int16), "x": rng.normal(size=n), "kind": kinds},
        schema=SCHEMA,
    )


def split(table: pa.Table, cuts: list[int]) -> list[pa.Table]:
    """``table`` cut at the given row offsets (repeated cuts give empty tables)."""
    bounds = [0, *cuts, table.num_rows]
    return [table.slice(a, b - a) for a, b in pairwise(bounds)]


def group_sizes(path) -> list[int]:
    meta = pq.ParquetFile(path).metadata
    return [meta.row_group(g).num_rows for g in range(meta.num_row_groups)]


# --- write_parquet_stream --------------------------------------------------------------------


def test_the_split_of_the_input_never_changes_the_bytes_or_the_row_groups(tmp_path):
    table = rows(100)
    splits = {
        "whole": [table],
        "rows": split(table, list(range(1, 100))),
        "uneven": split(table, [0, 3, 3, 40, 41, 77, 100]),  # empty tables at the start, middle and end
        "on_groups": split(table, [16, 32, 48]),
        "with_empty_extra": [table.schema.empty_table(), *split(table, [50]), table.slice(100)],
    }
    written = {}
    for name, tables in splits.items():
        path = tmp_path / f"{name}.parquet"
        assert write_parquet_stream(iter(tables), SCHEMA, path, GROUP) == 100
        written[name] = path.read_bytes()
        assert group_sizes(path) == [16] * 6 + [4]
    assert len(set(written.values())) == 1
    back = read_parquet(tmp_path / "whole.parquet")
    assert back.schema.equals(SCHEMA) and back.equals(table)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp-")] == []


def test_input_is_cast_to_the_schema_and_an_exact_multiple_has_no_short_group(tmp_path):
    table = rows(64)
    loose = pa.Table.from_pydict(
        {
            "id": table.column("id").cast(pa.int32()),
            "slot": table.column("slot").cast(pa.int64()),
            "x": table.column("x"),
            "kind": table.column("kind"),
        }
    )
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    assert write_parquet_stream([loose], SCHEMA, a, GROUP) == 64
    assert write_parquet_stream(split(table, [5, 30]), SCHEMA, b, GROUP) == 64
    assert group_sizes(a) == [16] * 4
    assert a.read_bytes() == b.read_bytes()
    assert read_parquet(a).equals(table)


def test_row_groups_larger_than_the_data_give_one_group(tmp_path):
    table = rows(30)
    path = tmp_path / "one.parquet"
    assert write_parquet_stream(split(table, [10, 20]), SCHEMA, path, 1000) == 30
    assert group_sizes(path) == [30]
    assert read_parquet(path).equals(table)


@pytest.mark.parametrize(
    "inputs",
    [[], [SCHEMA.empty_table()], [SCHEMA.empty_table()] * 3],
    ids=["none", "one_empty", "three_empty"],
)
def test_no_rows_give_a_readable_empty_file_with_the_schema(tmp_path, inputs):
    path = tmp_path / "empty.parquet"
    assert write_parquet_stream(iter(inputs), SCHEMA, path, GROUP) == 0
    back = read_parquet(path)
    assert back.num_rows == 0 and back.schema.equals(SCHEMA)
    assert pq.ParquetFile(path).schema_arrow.equals(SCHEMA)
    assert read_parquet_range(path, "id", 0, 10).num_rows == 0
    reference = tmp_path / "reference.parquet"
    write_parquet_stream([], SCHEMA, reference, GROUP)
    assert path.read_bytes() == reference.read_bytes()


def test_a_failing_input_leaves_no_file(tmp_path):
    def broken():
        yield rows(40)
        raise RuntimeError("upstream died")

    path = tmp_path / "t.parquet"
    with pytest.raises(RuntimeError, match="upstream died"):
        write_parquet_stream(broken(), SCHEMA, path, GROUP)
    assert list(tmp_path.iterdir()) == []


# --- read_parquet_range ----------------------------------------------------------------------


@pytest.fixture
def spied_groups(monkeypatch) -> list[list[int]]:
    """Records the row-group indices of every ParquetFile.read_row_groups call."""
    calls: list[list[int]] = []
    real = pq.ParquetFile.read_row_groups

    def spy(self, row_groups, *args, **kwargs):
        calls.append(list(row_groups))
        return real(self, row_groups, *args, **kwargs)

    monkeypatch.setattr(pq.ParquetFile, "read_row_groups", spy)
    return calls


def expected_groups(path, lo: int, hi: int) -> list[int]:
    """The groups whose id span meets [lo, hi], from the data itself (not from the statistics)."""
    ids = pq.read_table(path, columns=["id"]).column("id").to_numpy()
    bounds = np.cumsum([0, *group_sizes(path)])
    return [g for g, (a, b) in enumerate(pairwise(bounds)) if ids[a] <= hi and ids[b - 1] >= lo]


def test_read_parquet_range_returns_exactly_the_rows_in_range_reading_only_their_groups(
    tmp_path, spied_groups
):
    table = rows(200, seed=3)
    path = tmp_path / "t.parquet"
    write_parquet_stream(split(table, [7, 90]), SCHEMA, path, GROUP)
    ids = table.column("id").to_numpy()
    straddler = next(
        int(ids[i]) for i in range(GROUP, 200, GROUP) if ids[i - 1] == ids[i]
    )  # an id in two groups
    first, last = int(ids[0]), int(ids[-1])
    ranges = [
        (first, last),
        (first - 50, last + 50),
        (10, 20),
        (straddler, straddler),
        (int(ids[37]), int(ids[37])),
        (first, first),
        (last, last),
        (-100, first - 1),
        (last + 1, last + 100),
        (20, 10),
        (33, 34),
    ]
    for lo, hi in ranges:
        spied_groups.clear()
        got = read_parquet_range(path, "id", lo, hi)
        mask = pc.and_(pc.greater_equal(table.column("id"), lo), pc.less_equal(table.column("id"), hi))
        assert got.equals(table.filter(mask)), (lo, hi)
        assert got.schema.equals(SCHEMA)
        wanted = expected_groups(path, lo, hi)
        assert spied_groups == ([wanted] if wanted else []), (lo, hi)
    assert len(expected_groups(path, straddler, straddler)) == 2
    assert len(expected_groups(path, 10, 20)) < len(group_sizes(path))  # a middle range skips groups


def test_read_parquet_range_with_columns(tmp_path, spied_groups):
    table = rows(100)
    path = tmp_path / "t.parquet"
    write_parquet_stream([table], SCHEMA, path, GROUP)
    got = read_parquet_range(path, "id", 5, 12, columns=["x", "id"])
    mask = pc.and_(pc.greater_equal(table.column("id"), 5), pc.less_equal(table.column("id"), 12))
    assert got.column_names == ["x", "id"] and got.equals(table.filter(mask).select(["x", "id"]))
    none = read_parquet_range(path, "id", 1000, 2000, columns=["x", "id"])
    assert none.num_rows == 0 and none.column_names == ["x", "id"]


def test_read_parquet_range_of_a_missing_file_names_it(tmp_path):
    path = tmp_path / "sample" / "obstacles.parquet"
    with pytest.raises(InputError, match="obstacles.parquet: file: missing") as err:
        read_parquet_range(path, "id", 0, 1)
    assert err.value.file == str(path)


def test_read_parquet_range_of_a_corrupt_file_names_it(tmp_path):
    path = tmp_path / "bad.parquet"
    path.write_bytes(b"not parquet at all")
    with pytest.raises(InputError, match="bad.parquet: file: unreadable Parquet"):
        read_parquet_range(path, "id", 0, 1)


# --- on a URL --------------------------------------------------------------------------------


def test_stream_write_and_range_read_round_trip_on_memory(tmp_path, spied_groups):
    root = store_path(f"memory://lfhcp-test-{uuid4().hex}")
    try:
        table = rows(100)
        path = root / "sample" / "obstacles.parquet"
        assert write_parquet_stream(split(table, [0, 30, 31]), SCHEMA, path, GROUP) == 100
        assert list(list_files(root)) == ["sample/obstacles.parquet"]  # one object, no temporaries
        local = tmp_path / "local.parquet"
        write_parquet_stream([table], SCHEMA, local, GROUP)
        assert path.read_bytes() == local.read_bytes()
        assert read_parquet(path).equals(table)
        got = read_parquet_range(path, "id", 8, 15)
        mask = pc.and_(pc.greater_equal(table.column("id"), 8), pc.less_equal(table.column("id"), 15))
        assert got.equals(table.filter(mask))
        assert spied_groups == [expected_groups(local, 8, 15)] and len(spied_groups[0]) < len(
            group_sizes(local)
        )
        with pytest.raises(InputError, match="missing"):
            read_parquet_range(root / "sample" / "absent.parquet", "id", 0, 1)
    finally:
        if root.fs.exists(root.path):
            root.fs.rm(root.path, recursive=True)
