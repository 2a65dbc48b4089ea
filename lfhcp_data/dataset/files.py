"""File manifests: the (path, bytes, sha256) rows of a dataset folder, on disk or behind fsspec.

``manifest.parquet`` lists every file of its folder except itself, ``dataset.json`` and the run
store's markers, sorted by POSIX path relative to the folder. Hashing runs on a few threads
(:func:`lfhcp_data.store.hashing.hash_files`), so listing a 2 GB dataset is disk-bound.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import pyarrow as pa
import pyarrow.parquet as pq

from lfhcp_data.dataset.format import MANIFEST_SCHEMA, is_data_path
from lfhcp_data.errors import InputError
from lfhcp_data.layout import DATASET_JSON, LOCK, MANIFEST_FILE, MARKERS, PUBLISH_CLAIM, TMP_PREFIX
from lfhcp_data.store.hashing import hash_files
from lfhcp_data.store.location import StorePath, list_files

#: Names never listed in a manifest: the manifest itself, dataset.json (it holds the manifest's
#: hash) and the run store's own files (stage manifest, markers, lock).
UNLISTED = frozenset({MANIFEST_FILE, DATASET_JSON, LOCK, PUBLISH_CLAIM, *MARKERS})
#: Suffix of the temporaries zarr's own LocalStore writes (``<key>.<uuid>.partial``) and leaves when
#: killed. This package no longer writes a dataset through LocalStore, but a render folder of an
#: older version, or one another zarr writer touched, may hold them: they are never data.
ZARR_PARTIAL = ".partial"


@dataclass(frozen=True, order=True)
class FileRow:
    """One manifest row."""

    path: str
    bytes: int
    sha256: str


def listed(rel: str) -> bool:
    """Whether a relative POSIX path belongs in a manifest (not a marker, temporary or the manifest)."""
    parts = rel.split("/")
    return rel not in UNLISTED and not any(
        p.startswith(TMP_PREFIX) or p.endswith(ZARR_PARTIAL) for p in parts
    )


def folder_rows(
    folder: StorePath,
    progress: Callable[[int], None] | None = None,
    known: Mapping[str, FileRow] | None = None,
) -> list[FileRow]:
    """Manifest rows of every listed file under ``folder`` (a path or URL), hashed on HASH_THREADS threads.

    A file of ``known`` (rows its writer hashed) whose size matches is not read again.
    """
    sizes = {rel: size for rel, size in sorted(list_files(folder).items()) if listed(rel)}
    digests = hash_files(folder, sizes, known, progress)
    return [FileRow(rel, size, digests[rel]) for rel, size in sizes.items()]


def manifest_table(rows: Iterable[FileRow]) -> pa.Table:
    """``manifest.parquet``'s table: rows sorted by path, MANIFEST_SCHEMA."""
    ordered = sorted(rows)
    return pa.Table.from_pydict(
        {
            "path": [r.path for r in ordered],
            "bytes": [r.bytes for r in ordered],
            "sha256": [r.sha256 for r in ordered],
        },
        schema=MANIFEST_SCHEMA,
    )


def manifest_bytes(rows: Iterable[FileRow]) -> bytes:
    """The Parquet bytes of a manifest (deterministic for equal rows and the same pyarrow)."""
    sink = pa.BufferOutputStream()
    pq.write_table(manifest_table(rows), sink, compression="zstd", store_schema=True)
    return sink.getvalue().to_pybytes()


def parse_manifest(table: pa.Table, file: str) -> list[FileRow]:
    """Manifest rows of a table read from ``file``, refusing a table of another schema."""
    if not table.schema.equals(MANIFEST_SCHEMA, check_metadata=False):
        raise InputError(
            file,
            "schema",
            f"columns {table.schema.names} differ from path, bytes, sha256",
            "re-publish the dataset",
        )
    cols = table.to_pydict()
    return [FileRow(p, int(b), s) for p, b, s in zip(cols["path"], cols["bytes"], cols["sha256"])]


def data_rows(rows: Iterable[FileRow]) -> list[FileRow]:
    """The rows of the data files (``dataset.zarr/**`` and ``samples.parquet``), which fingerprint it."""
    return sorted(r for r in rows if is_data_path(r.path))
