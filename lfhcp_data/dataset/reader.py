"""Opening a published version (a local folder or any fsspec URL) for reading.

``open_dataset`` refuses a folder without ``dataset.json`` (a publish in progress or interrupted, or
not a dataset at all) and a dataset of another major format version, with distinct errors for too
old and too new. Nothing here holds an open file or event loop, so a ``Dataset`` is cheap to pickle
into DataLoader workers and reopen there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import fsspec
import pyarrow as pa
import pyarrow.parquet as pq
import zarr
from fsspec.implementations.local import LocalFileSystem
from pydantic import ValidationError

from ..errors import InputError
from ..store import arrays
from ..store.location import store_path
from .files import FileRow, parse_manifest
from .format import DATASET_ENTRIES, DATASET_JSON, DATASET_ZARR, MANIFEST_FILE, SAMPLES_FILE, SEMVER, check_format
from .info import ArrayInfo, DatasetInfo


def resolve(url: str, storage_options: dict[str, Any] | None = None) -> tuple[fsspec.AbstractFileSystem, str]:
    """The filesystem and the folder's path on it for a local path or an fsspec URL."""
    fs, root = fsspec.core.url_to_fs(str(url), **(storage_options or {}))
    return fs, root.rstrip("/") or "/"


def is_local(fs: fsspec.AbstractFileSystem) -> bool:
    """Whether ``fs`` is the local disk (then Zarr reads through its LocalStore, without fsspec)."""
    return isinstance(fs, LocalFileSystem)


def read_json_file(fs: fsspec.AbstractFileSystem, path: str, label: str) -> dict[str, Any]:
    """A JSON object from ``path``, or an InputError naming ``label``."""
    with fs.open(path, "rb") as f:
        return json_object(f.read(), label)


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
    """A DatasetInfo from a parsed ``dataset.json``: format version first, then every field."""
    check_format(document.get("format"), label)
    try:
        return DatasetInfo.model_validate(document)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "dataset.json"
        raise InputError(label, where, err["msg"], "re-publish the dataset (dataset.json must not be edited)") from None


def _missing_info(fs: fsspec.AbstractFileSystem, root: str, url: str) -> InputError:
    """The error for a folder without dataset.json, with the most useful fix for what is there."""
    label = f"{url.rstrip('/')}/{DATASET_JSON}"
    try:
        names = {p.rstrip("/").rsplit("/", 1)[-1] for p in fs.ls(root, detail=False)}
    except (FileNotFoundError, NotADirectoryError):
        return InputError(url, "path", "no such folder", "give the folder (or URL) of a published dataset version")
    versions = sorted(n for n in names if SEMVER.match(n) and fs.exists(f"{root}/{n}/{DATASET_JSON}"))
    if versions:
        return InputError(label, "file", "missing: this is the parent of published versions", f"point at a version folder, e.g. {url.rstrip('/')}/{versions[-1]} (versions: {', '.join(versions)})")
    if names & (DATASET_ENTRIES - {DATASET_JSON}):
        return InputError(label, "file", "missing: the dataset is incomplete (a publish is in progress or was interrupted)", "wait for the publish to finish, or run lfhcp-data publish again")
    return InputError(label, "file", "missing: not a published lfhcp dataset", "publish one with lfhcp-data publish --run RUN --to DEST --version X.Y.Z")


@dataclass
class Dataset:
    """A published version opened for reading: its DatasetInfo, tables and Zarr arrays.

    ``url`` is the version folder as given (a path or fsspec URL); ``storage_options`` go to fsspec
    (e.g. ``{"endpoint_url": ...}`` for an S3-compatible server).
    """

    url: str
    info: DatasetInfo
    storage_options: dict[str, Any] = field(default_factory=dict)

    def __getstate__(self) -> dict[str, Any]:
        # The filesystem is re-created where the object lands (e.g. in a DataLoader worker).
        return {k: v for k, v in self.__dict__.items() if k != "_fs_root"}

    @cached_property
    def _fs_root(self) -> tuple[fsspec.AbstractFileSystem, str]:
        return resolve(self.url, self.storage_options)

    @property
    def fs(self) -> fsspec.AbstractFileSystem:
        """The filesystem the dataset lives on."""
        return self._fs_root[0]

    def path(self, rel: str) -> str:
        """The filesystem path of a file of the dataset, given relative to its folder."""
        return f"{self._fs_root[1]}/{rel}"

    def group(self) -> zarr.Group:
        """``dataset.zarr`` opened read-only."""
        return open_group(self.url, self.storage_options)

    def samples(self, columns: list[str] | None = None) -> pa.Table:
        """``samples.parquet`` (all columns, or the ones named)."""
        with self.fs.open(self.path(SAMPLES_FILE), "rb") as f:
            return pq.read_table(f, columns=columns)

    def manifest(self) -> list[FileRow]:
        """The rows of ``manifest.parquet``."""
        with self.fs.open(self.path(MANIFEST_FILE), "rb") as f:
            return parse_manifest(pq.read_table(f), f"{self.url}/{MANIFEST_FILE}")


def open_group(url: str, storage_options: dict[str, Any] | None = None) -> zarr.Group:
    """``<url>/dataset.zarr`` opened read-only: through zarr's LocalStore on disk, FsspecStore elsewhere."""
    return arrays.open_group(store_path(url, storage_options) / DATASET_ZARR)


def open_dataset(url: str, storage_options: dict[str, Any] | None = None) -> Dataset:
    """Open a published version, refusing a folder without dataset.json or of another major format."""
    url = str(url)
    fs, root = resolve(url, storage_options)
    info_path = f"{root}/{DATASET_JSON}"
    if not fs.isfile(info_path):
        raise _missing_info(fs, root, url)
    label = f"{url.rstrip('/')}/{DATASET_JSON}"
    info = parse_info(read_json_file(fs, info_path, label), label)
    # A local folder is kept as an absolute path, so workers started elsewhere find it.
    return Dataset(root if is_local(fs) else url.rstrip("/"), info, dict(storage_options or {}))


def array_infos(group: zarr.Group) -> dict[str, ArrayInfo]:
    """Shape, dtype, chunk and shard shape of every array in a Zarr group, by name."""
    infos = {}
    for name, array in sorted(group.arrays()):
        shards = array.shards or array.chunks
        infos[name] = ArrayInfo(dtype=str(array.dtype), shape=list(array.shape), chunks=list(array.chunks), shards=list(shards))
    return infos
