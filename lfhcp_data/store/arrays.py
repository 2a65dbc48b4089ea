"""Zarr v3 group and array creation with the project's codecs, on disk or behind a URL."""

from __future__ import annotations

from typing import Any

import numpy as np
import zarr
from zarr.codecs import ZstdCodec
from zarr.storage import FsspecStore, LocalStore

from lfhcp_data.errors import InputError
from lfhcp_data.store.location import StorePath, is_remote


def zarr_store(path: StorePath, read_only: bool) -> Any:
    """The Zarr store of a group or array at ``path``: a LocalStore on disk, an FsspecStore for a URL."""
    if is_remote(path):
        return FsspecStore.from_url(str(path), read_only=read_only)
    return LocalStore(str(path), read_only=read_only)


def open_new_group(path: StorePath, attributes: dict | None = None) -> zarr.Group:
    """Create an empty Zarr v3 group at ``path`` (which must not exist yet)."""
    return zarr.open_group(
        store=zarr_store(path, read_only=False), mode="w-", zarr_format=3, attributes=attributes or {}
    )


def create_array(
    group: zarr.Group,
    name: str,
    shape: tuple[int, ...],
    dtype: str | np.dtype,
    chunk_rows: int,
    zstd_level: int,
    shard_rows: int | None = None,
    fill_value: float | int | None = None,
) -> zarr.Array:
    """An array chunked (and optionally sharded) along axis 0 only, zstd-compressed when level > 0."""
    rows = max(1, min(chunk_rows, shape[0] or 1))
    chunks = (rows,) + tuple(shape[1:])
    shards = None
    if shard_rows is not None:
        per = max(1, shard_rows // rows) * rows
        shards = (per,) + tuple(shape[1:])
    return group.create_array(
        name,
        shape=shape,
        dtype=dtype,
        chunks=chunks,
        shards=shards,
        compressors=ZstdCodec(level=zstd_level) if zstd_level > 0 else None,
        fill_value=fill_value,
    )


def array(group: zarr.Group, name: str) -> zarr.Array:
    """The array ``name`` of ``group``; an InputError naming it when it is missing or is a group."""
    node = group.get(name)
    if not isinstance(node, zarr.Array):
        raise InputError(
            f"{group.store_path}/{name}",
            "array",
            "missing, or a group rather than an array",
            "re-run the stage that writes it",
        )
    return node


def read(group: zarr.Group, name: str, selection: Any = slice(None)) -> np.ndarray:
    """``group[name][selection]`` as a numpy array (the array checked to be one)."""
    return np.asarray(array(group, name)[selection])


def open_group(path: StorePath) -> zarr.Group:
    """Open an existing Zarr v3 group read-only."""
    return zarr.open_group(store=zarr_store(path, read_only=True), mode="r", zarr_format=3)
