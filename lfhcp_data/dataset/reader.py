"""Opening a published version (a local folder or any fsspec URL) for reading, without trusting it.

``open_dataset`` refuses a folder without ``dataset.json`` (a publish in progress or interrupted, or
not a dataset at all) and a dataset of another major format version, with distinct errors for too
old and too new. Every read goes through :class:`~lfhcp_data.dataset.folder.DatasetFolder` (plain
files only, bounded sizes, missing chunks refused), and before any chunk is decoded the arrays'
metadata and ``samples.parquet``'s values are checked against format v1 and ``dataset.json``
(:mod:`lfhcp_data.dataset.checks`). Nothing here holds an open file or event loop, so a ``Dataset``
is cheap to pickle into DataLoader workers and reopen there.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import zarr
from pydantic import ValidationError

from lfhcp_data.dataset.checks import check_array_metadata, check_layout, check_samples
from lfhcp_data.dataset.files import FileRow, parse_manifest
from lfhcp_data.dataset.folder import (
    MAX_METADATA_BYTES,
    DatasetFolder,
    empty_chunks,
    index_bytes,
    missing_chunk_error,
)
from lfhcp_data.dataset.format import ARRAY_SPECS, ARRAYS, DATASET_ENTRIES, SEMVER, Layout, check_format
from lfhcp_data.dataset.info import ArrayInfo, DatasetInfo
from lfhcp_data.errors import InputError
from lfhcp_data.layout import DATASET_JSON, DATASET_ZARR, MANIFEST_FILE, SAMPLES_FILE
from lfhcp_data.store.arrays import read
from lfhcp_data.store.location import configure_storage, is_remote

MAX_INFO_BYTES = 16 << 20  # dataset.json: the configuration, lineage and counts take a few hundred kB


def json_object(data: bytes, label: str) -> dict[str, Any]:
    """A JSON object from a file's bytes, or an InputError naming ``label``."""
    try:
        document = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(label, "json", f"not valid JSON ({exc})", "re-publish the dataset") from None
    if not isinstance(document, dict):
        raise InputError(label, "json", "not a JSON object", "re-publish the dataset")
    return document


def parse_info(document: dict[str, Any], label: str) -> DatasetInfo:
    """A DatasetInfo from a parsed ``dataset.json``: format version first, then every field and the layout's bounds."""
    check_format(document.get("format"), label)
    try:
        info = DatasetInfo.model_validate(document)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "dataset.json"
        raise InputError(
            label, where, err["msg"], "re-publish the dataset (dataset.json must not be edited)"
        ) from None
    check_layout(info.counts.sequences, info.k_slots, info.rows_per_chunk, info.rows_per_shard, label)
    return info


def _missing_info(folder: DatasetFolder) -> InputError:
    """The error for a folder without dataset.json, with the most useful fix for what is there."""
    url, label = folder.label, f"{folder.label}/{DATASET_JSON}"
    if not folder.files and not folder.root.exists():
        return InputError(
            url, "path", "no such folder", "give the folder (or URL) of a published dataset version"
        )
    names = {rel.split("/", 1)[0] for rel in folder.files}
    versions = sorted(
        {
            name
            for rel in folder.files
            if (name := rel.split("/", 1)[0]) and SEMVER.match(name) and rel == f"{name}/{DATASET_JSON}"
        }
    )
    if versions:
        return InputError(
            label,
            "file",
            "missing: this is the parent of published versions",
            f"point at a version folder, e.g. {url}/{versions[-1]} (versions: {', '.join(versions)})",
        )
    if names & (DATASET_ENTRIES - {DATASET_JSON}):
        return InputError(
            label,
            "file",
            "missing: the dataset is incomplete (a publish is in progress or was interrupted)",
            "wait for the publish to finish, or run lfhcp-data publish again",
        )
    return InputError(
        label,
        "file",
        "missing: not a published lfhcp dataset",
        "publish one with lfhcp-data publish --run RUN --to DEST --version X.Y.Z",
    )


@dataclass
class Dataset:
    """A published version opened for reading: its DatasetInfo, tables and Zarr arrays, each read checked.

    ``url`` is the version folder (an absolute path on disk, else the URL as given); its fsspec
    options live in fsspec's configuration (``lfhcp_data.store.location.configure_storage``).
    """

    url: str
    info: DatasetInfo
    folder: DatasetFolder

    @property
    def layout(self) -> Layout:
        """Sequences, slots, chunk and shard rows, as dataset.json declares them."""
        return layout_of(self.folder, self.info)

    def group(self) -> zarr.Group:
        """``dataset.zarr`` read-only, after every array's metadata is checked against format v1 and dataset.json
        (reads through it refuse a missing shard file; :meth:`arrays` also checks each chunk is present)."""
        return checked_group(self.folder, self.layout)

    def arrays(self) -> CheckedArrays:
        """The arrays for reading rows, every chunk checked present and intact (see CheckedArrays)."""
        return CheckedArrays(self.folder, self.layout)

    def samples(self, columns: list[str] | None = None) -> pa.Table:
        """``samples.parquet`` (all columns, or the ones named), its values checked against format v1."""
        table = read_samples(self.folder, self.info.counts.sequences, self.info.k_slots)
        return table if columns is None else table.select(columns)

    def manifest(self) -> list[FileRow]:
        """The rows of ``manifest.parquet``."""
        limit = 1024 * (len(ARRAYS) * (self.info.counts.sequences // self.info.rows_per_shard + 1) + 64)
        data = self.folder.read_bytes(MANIFEST_FILE, limit)
        return parse_manifest(_parquet(data, f"{self.url}/{MANIFEST_FILE}"), f"{self.url}/{MANIFEST_FILE}")


def layout_of(folder: DatasetFolder, info: DatasetInfo | None) -> Layout:
    """The layout of a dataset folder: dataset.json's for a published version (``info``), else the one its
    group's attributes record (a run's render folder), refused when format v1 does not allow it."""
    if info is not None:
        return Layout(info.counts.sequences, info.k_slots, info.rows_per_chunk, info.rows_per_shard)
    label = f"{folder.label}/{DATASET_ZARR}/zarr.json"
    attributes = json_object(folder.read_bytes(f"{DATASET_ZARR}/zarr.json", MAX_METADATA_BYTES), label).get(
        "attributes"
    )
    if not isinstance(attributes, dict):
        raise InputError(
            label,
            "attributes",
            "missing",
            "point at a dataset of format v1 (a published version or a run's render folder)",
        )
    check_format(attributes.get("format"), label)
    values = [attributes.get(key) for key in ("n_sequences", "k_slots", "rows_per_chunk", "rows_per_shard")]
    n, k, chunk, shard = (v if isinstance(v, int) and not isinstance(v, bool) else None for v in values)
    if n is None or k is None or chunk is None or shard is None:
        raise InputError(
            label, "attributes", f"layout {values} is not four integers", "re-render the dataset"
        )
    check_layout(n, k, chunk, shard, label)
    return Layout(n, k, chunk, shard)


def checked_group(folder: DatasetFolder, layout: Layout) -> zarr.Group:
    """``dataset.zarr`` of ``folder`` read-only, once every array of format v1 is present with exactly the
    format's metadata for ``layout`` (checked before any chunk is decoded)."""
    for spec in ARRAYS:
        rel = f"{DATASET_ZARR}/{spec.name}/zarr.json"
        label = f"{folder.label}/{rel}"
        if not folder.exists(rel):
            raise InputError(
                label, "array", f"{spec.name} missing", "point at a dataset of format v1, or re-publish it"
            )
        document = json_object(folder.read_bytes(rel, MAX_METADATA_BYTES), label)
        check_array_metadata(
            spec.name,
            document,
            layout.n_sequences,
            layout.k_slots,
            layout.rows_per_chunk,
            layout.rows_per_shard,
            label,
        )
    return folder.group()


class CheckedArrays:
    """``dataset.zarr`` of a dataset folder for reading rows: every array's metadata checked against
    format v1 first, and every chunk a read touches checked to be present (a shard file, and the chunk in
    its index) before it is decoded, so missing data is an error, never fill values; a chunk that fails
    its checksum or its codec is an error naming the array and the rows. Shard indexes are read once."""

    def __init__(self, folder: DatasetFolder, layout: Layout):
        self.folder, self.layout = folder, layout
        self.group = checked_group(folder, layout)
        self._present: set[tuple[str, int]] = set()  # (array, shard) whose index has been checked

    def rows(self, names: Iterable[str], start: int, stop: int) -> dict[str, np.ndarray]:
        """Rows ``[start, stop)`` of each array of ``names``."""
        out = {}
        for name in names:
            self._check_present(name, start, stop)
            try:
                out[name] = read(self.group, name, slice(start, stop))
            except InputError:
                raise
            except Exception as exc:  # zarr and its codecs raise many kinds for a corrupt chunk
                raise InputError(
                    f"{self.folder.label}/{DATASET_ZARR}/{name}",
                    "chunk",
                    f"sequences {start}..{stop - 1} cannot be decoded ({type(exc).__name__}: {exc})",
                    "restore the file (lfhcp-data verify names every bad one) or re-publish the dataset",
                ) from None
        return out

    def _check_present(self, name: str, start: int, stop: int) -> None:
        layout = self.layout
        if stop <= start:
            return
        for shard in range(start // layout.rows_per_shard, (stop - 1) // layout.rows_per_shard + 1):
            if (name, shard) in self._present:
                continue
            trailing = len(ARRAY_SPECS[name].trailing)
            rel = f"{DATASET_ZARR}/{name}/c/{shard}" + "/0" * trailing
            label = f"{self.folder.label}/{rel}"
            if not self.folder.exists(rel):
                raise InputError(
                    label,
                    "chunk",
                    f"shard {shard} missing although the array's shape includes it (it would read as fill values)",
                    "restore the file, or re-publish the dataset; lfhcp-data verify lists every missing one",
                )
            gaps = empty_chunks(self.folder.read_tail(rel, index_bytes(layout)), layout, shard)
            first, last = layout.shard_rows(shard)
            wanted = range(max(start, first) - first, min(stop, last) - first)
            for chunk in gaps:
                rows = range(int(chunk) * layout.rows_per_chunk, (int(chunk) + 1) * layout.rows_per_chunk)
                if range(max(rows.start, wanted.start), min(rows.stop, wanted.stop)):
                    raise missing_chunk_error(label, layout, shard, int(chunk))
            if not len(gaps):
                self._present.add((name, shard))


def read_samples(folder: DatasetFolder, n: int, k: int) -> pa.Table:
    """``samples.parquet`` of ``folder``, bounded in size and checked for ``n`` sequences of ``k`` slots."""
    label = f"{folder.label}/{SAMPLES_FILE}"
    table = _parquet(folder.read_bytes(SAMPLES_FILE, 256 * n + (4 << 20)), label)
    check_samples(table, n, k, label)
    return table


def _parquet(data: bytes, label: str) -> pa.Table:
    try:
        return pq.read_table(pa.BufferReader(data))
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(label, "file", f"unreadable Parquet ({exc})", "re-publish the dataset") from None


def open_dataset(url: str, storage_options: dict[str, Any] | None = None) -> Dataset:
    """Open a published version, refusing a folder without dataset.json, of another major format, or
    whose dataset.json declares a layout format v1 does not allow. ``storage_options`` are
    registered for the URL's filesystem (fsspec configuration)."""
    url = str(url)
    configure_storage(url, storage_options or {})
    folder = DatasetFolder(url)
    if not folder.exists(DATASET_JSON):
        raise _missing_info(folder)
    label = f"{folder.label}/{DATASET_JSON}"
    info = parse_info(json_object(folder.read_bytes(DATASET_JSON, MAX_INFO_BYTES), label), label)
    # A local folder is kept as an absolute path, so workers started elsewhere find it.
    return Dataset(folder.label if is_remote(folder.root) else str(folder.root.absolute()), info, folder)


def as_dataset(
    source: str | os.PathLike[str] | Dataset, storage_options: dict[str, Any] | None = None
) -> Dataset:
    """``source`` itself when it is already an opened Dataset (e.g. a run's render output,
    ``publish.run_dataset``), else the published version at that path or URL (:func:`open_dataset`)."""
    return source if isinstance(source, Dataset) else open_dataset(str(source), storage_options)


def array_infos(group: zarr.Group) -> dict[str, ArrayInfo]:
    """Shape, dtype, chunk and shard shape of every array in a Zarr group, by name."""
    infos = {}
    for name, array in sorted(group.arrays()):
        shards = array.shards or array.chunks
        infos[name] = ArrayInfo(
            dtype=str(array.dtype), shape=list(array.shape), chunks=list(array.chunks), shards=list(shards)
        )
    return infos
