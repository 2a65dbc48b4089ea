"""File manifests: the (path, bytes, sha256) rows of a dataset folder, on disk or behind fsspec.

``manifest.parquet`` lists every file of its folder except itself, ``dataset.json`` and the run
store's markers, sorted by POSIX path relative to the folder. Hashing runs on a few threads
(hashlib releases the GIL on large buffers), so listing a 2 GB dataset is disk-bound.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputError
from ..store.location import StorePath, list_files
from ..store.paths import TMP_PREFIX
from ..store.run import MARKERS
from .format import DATASET_JSON, MANIFEST_FILE, MANIFEST_SCHEMA, is_data_path

BLOCK = 1 << 22
HASH_THREADS = 4
#: Names never listed in a manifest: the manifest itself, dataset.json (it holds the manifest's
#: hash) and the run store's own files (stage manifest, markers, lock).
UNLISTED = frozenset({MANIFEST_FILE, DATASET_JSON, ".lock", *MARKERS})


@dataclass(frozen=True, order=True)
class FileRow:
    """One manifest row."""

    path: str
    bytes: int
    sha256: str


def listed(rel: str) -> bool:
    """Whether a relative POSIX path belongs in a manifest (not a marker, temporary or the manifest)."""
    parts = rel.split("/")
    return rel not in UNLISTED and not any(p.startswith(TMP_PREFIX) or p.endswith(".partial") for p in parts)


def sha256_stream(open_file: Callable[[], Any], progress: Callable[[int], None] | None = None) -> str:
    """Hex sha256 of a binary file object's bytes, reading 4 MiB blocks; reports bytes read."""
    h = hashlib.sha256()
    with open_file() as f:
        while block := f.read(BLOCK):
            h.update(block)
            if progress is not None:
                progress(len(block))
    return h.hexdigest()


def folder_rows(folder: StorePath, progress: Callable[[int], None] | None = None,
                known: Mapping[str, FileRow] | None = None) -> list[FileRow]:
    """Manifest rows of every listed file under ``folder`` (a path or URL), hashed on HASH_THREADS threads.

    A file of ``known`` (rows its writer hashed) whose size matches is not read again.
    """
    sizes = list_files(folder)
    paths = sorted(p for p in sizes if listed(p))
    known = known or {}

    def row(rel: str) -> FileRow:
        if (hashed := known.get(rel)) is not None and hashed.bytes == sizes[rel]:
            return hashed
        path = folder / rel
        return FileRow(rel, sizes[rel], sha256_stream(lambda: path.open("rb"), progress))

    with ThreadPoolExecutor(HASH_THREADS) as pool:
        return list(pool.map(row, paths))


def manifest_table(rows: Iterable[FileRow]) -> pa.Table:
    """``manifest.parquet``'s table: rows sorted by path, MANIFEST_SCHEMA."""
    ordered = sorted(rows)
    return pa.Table.from_pydict({
        "path": [r.path for r in ordered],
        "bytes": [r.bytes for r in ordered],
        "sha256": [r.sha256 for r in ordered],
    }, schema=MANIFEST_SCHEMA)


def manifest_bytes(rows: Iterable[FileRow]) -> bytes:
    """The Parquet bytes of a manifest (deterministic for equal rows and the same pyarrow)."""
    sink = pa.BufferOutputStream()
    pq.write_table(manifest_table(rows), sink, compression="zstd", store_schema=True)
    return sink.getvalue().to_pybytes()


def parse_manifest(table: pa.Table, file: str) -> list[FileRow]:
    """Manifest rows of a table read from ``file``, refusing a table of another schema."""
    if not table.schema.equals(MANIFEST_SCHEMA, check_metadata=False):
        raise InputError(file, "schema", f"columns {table.schema.names} differ from path, bytes, sha256", "re-publish the dataset")
    cols = table.to_pydict()
    return [FileRow(p, int(b), s) for p, b, s in zip(cols["path"], cols["bytes"], cols["sha256"])]


def data_rows(rows: Iterable[FileRow]) -> list[FileRow]:
    """The rows of the data files (``dataset.zarr/**`` and ``samples.parquet``), which fingerprint it."""
    return sorted(r for r in rows if is_data_path(r.path))
