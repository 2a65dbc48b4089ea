"""What a reader checks about a dataset before it trusts any of its bytes (format v1).

- :func:`check_layout`: the sizes ``dataset.json`` declares keep every decoded chunk under
  MAX_CHUNK_BYTES, whatever a file claims;
- :func:`check_array_metadata`: an array's ``zarr.json`` is exactly what format v1 writes for that
  layout (dtype, shape, chunk and shard shape, the codec chain), checked before any chunk is decoded,
  so a "decompression bomb" (a tiny file declaring a huge chunk) is refused unread;
- :func:`check_samples`: ``samples.parquet``'s values, not only its schema: one row per sequence in
  array order, known kinds, ids and steps in range, slot counts within K.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyarrow as pa

from lfhcp_data.dataset.format import ARRAY_SPECS, SAMPLES_SCHEMA, SEQUENCE_KINDS
from lfhcp_data.errors import InputError

MAX_CHUNK_BYTES = 256 << 20  # one decoded chunk of any array (format v1 writes about 2 MB of scans)
MAX_INDEX = 2**40  # window ids, odometry steps, recordings: beyond any recording, far from int64 overflow
SHARD_CODEC = "sharding_indexed"
INNER_CODECS = (
    ("bytes", "blosc"),
    ("bytes", "blosc", "crc32c"),
)  # datasets of 0.1.0 lack the per-chunk checksum
INDEX_CODECS = ("bytes", "crc32c")


def row_bytes(k_slots: int) -> int:
    """Bytes one sequence takes in the largest array of format v1, decoded."""
    return max(
        int(np.dtype(spec.dtype).itemsize * math.prod(spec.shape(1, k_slots)))
        for spec in ARRAY_SPECS.values()
    )


def check_layout(
    n_sequences: int, k_slots: int, rows_per_chunk: int, rows_per_shard: int, label: str
) -> None:
    """Refuse a layout whose chunks would decode into more than MAX_CHUNK_BYTES, or that is not whole chunks per shard."""
    if not 0 <= k_slots <= 4096 or n_sequences < 0:
        raise InputError(
            label,
            "k_slots",
            f"{k_slots} obstacle slots and {n_sequences} sequences are outside format v1's bounds",
            "re-publish the dataset",
        )
    if rows_per_chunk < 1 or rows_per_shard < rows_per_chunk or rows_per_shard % rows_per_chunk:
        raise InputError(
            label,
            "rows_per_shard",
            f"{rows_per_shard} is not a multiple of rows_per_chunk {rows_per_chunk}",
            "re-publish the dataset",
        )
    decoded = rows_per_chunk * row_bytes(k_slots)
    if decoded > MAX_CHUNK_BYTES:
        raise InputError(
            label,
            "rows_per_chunk",
            f"{rows_per_chunk} sequences a chunk decode into {decoded:,} bytes, more than the "
            f"{MAX_CHUNK_BYTES:,} a reader accepts",
            "re-publish with smaller chunks (render.rows_per_chunk)",
        )


def check_array_metadata(
    name: str,
    document: dict[str, Any],
    n_sequences: int,
    k_slots: int,
    rows_per_chunk: int,
    rows_per_shard: int,
    label: str,
) -> None:
    """Refuse an array ``zarr.json`` (parsed) that is not format v1's for this layout; ``label`` names the file."""
    spec = ARRAY_SPECS.get(name)
    if spec is None:
        raise InputError(label, "array", f"{name!r} is not an array of format v1", "re-publish the dataset")
    shape = list(spec.shape(n_sequences, k_slots))
    trailing = shape[1:]
    expected = {
        "zarr_format": 3,
        "node_type": "array",
        "data_type": spec.dtype,
        "shape": shape,
        "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": [rows_per_shard, *trailing]}},
        "chunk_key_encoding": {"name": "default", "configuration": {"separator": "/"}},
    }
    for key, want in expected.items():
        if document.get(key) != want:
            raise InputError(
                label,
                key,
                f"is {document.get(key)!r}, format v1 has {want!r} for {n_sequences} sequences",
                "re-publish the dataset",
            )
    if document.get("storage_transformers", []) != []:
        raise InputError(label, "storage_transformers", "not empty", "re-publish the dataset")
    codecs = document.get("codecs")
    if not (
        isinstance(codecs, list)
        and len(codecs) == 1
        and isinstance(codecs[0], dict)
        and codecs[0].get("name") == SHARD_CODEC
    ):
        raise InputError(
            label,
            "codecs",
            f"{_names(codecs)}, format v1 stores arrays as one {SHARD_CODEC} codec",
            "re-publish the dataset",
        )
    config = codecs[0].get("configuration") or {}
    if config.get("chunk_shape") != [rows_per_chunk, *trailing]:
        raise InputError(
            label,
            "codecs.chunk_shape",
            f"{config.get('chunk_shape')!r}, format v1 has {[rows_per_chunk, *trailing]!r}",
            "re-publish the dataset",
        )
    if tuple(_names(config.get("codecs"))) not in INNER_CODECS:
        raise InputError(
            label,
            "codecs.codecs",
            f"{_names(config.get('codecs'))}, format v1 has one of {[list(c) for c in INNER_CODECS]}",
            "re-publish the dataset",
        )
    if (
        tuple(_names(config.get("index_codecs"))) != INDEX_CODECS
        or config.get("index_location", "end") != "end"
    ):
        raise InputError(
            label,
            "codecs.index_codecs",
            f"{_names(config.get('index_codecs'))}, format v1 has {list(INDEX_CODECS)}",
            "re-publish the dataset",
        )


def _names(codecs: Any) -> list[str]:
    return (
        [str(c.get("name")) if isinstance(c, dict) else repr(c) for c in codecs]
        if isinstance(codecs, list)
        else [repr(codecs)]
    )


def check_samples(table: pa.Table, n_sequences: int, k_slots: int, label: str) -> None:
    """Refuse a ``samples.parquet`` table whose schema or values format v1 does not allow."""
    if not table.schema.equals(SAMPLES_SCHEMA, check_metadata=False):
        if table.schema.names != SAMPLES_SCHEMA.names:
            problem = f"columns {table.schema.names} differ from format v1's {SAMPLES_SCHEMA.names}"
        else:
            wrong = next(f for f, want in zip(table.schema, SAMPLES_SCHEMA) if not f.equals(want))
            problem = f"columns: {wrong.name} is {wrong.type}{' (nullable)' if wrong.nullable else ''}, format v1 has {SAMPLES_SCHEMA.field(wrong.name).type}"
        raise InputError(label, "schema", problem, "re-publish the dataset")
    if table.num_rows != n_sequences:
        raise InputError(
            label,
            "rows",
            f"{table.num_rows} rows, but the arrays hold {n_sequences} sequences",
            "re-publish the dataset",
        )
    column = {name: table.column(name).to_numpy(zero_copy_only=False) for name in SAMPLES_SCHEMA.names}
    if not np.array_equal(column["sequence_id"], np.arange(n_sequences)):
        raise InputError(
            label,
            "sequence_id",
            "not 0 .. n-1 in order",
            "re-publish the dataset",
            row=_first(column["sequence_id"] != np.arange(n_sequences)),
        )
    bounds = {
        "window_id": (0, MAX_INDEX),
        "base_step": (0, MAX_INDEX),
        "recording": (0, MAX_INDEX),
        "sample_id": (0, MAX_INDEX),
        "n_critical": (0, k_slots),
        "n_random": (0, k_slots),
    }
    for name, (low, high) in bounds.items():
        bad = (column[name] < low) | (column[name] > high)
        if bad.any():
            row = _first(bad)
            raise InputError(
                label,
                name,
                f"{column[name][row]} is outside {low} .. {high}",
                "re-publish the dataset",
                row=row,
            )
    total = column["n_critical"] + column["n_random"]
    if (total > k_slots).any():
        raise InputError(
            label,
            "n_critical",
            f"critical plus random obstacles exceed the {k_slots} slots",
            "re-publish the dataset",
            row=_first(total > k_slots),
        )
    unknown = ~np.isin(column["kind"], SEQUENCE_KINDS)
    if unknown.any():
        row = _first(unknown)
        raise InputError(
            label,
            "kind",
            f"{column['kind'][row]!r} is not one of {SEQUENCE_KINDS}",
            "re-publish the dataset",
            row=row,
        )


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])
