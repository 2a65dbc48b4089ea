"""A dataset folder read without trusting it: plain files only, nothing outside it, nothing unbounded.

Datasets come from other people. Every read of one goes through :class:`DatasetFolder`:

- its listing (once per process) refuses symbolic links and special files (devices, pipes,
  sockets) anywhere inside the folder on disk, and names that climb out of it; an object store
  has neither;
- a file is read only if the listing holds it, only up to a size bound the caller gives (metadata,
  tables), and on disk only as a regular file opened without following a link;
- Zarr reads go through :class:`GuardedStore`: a chunk (shard) file that the array's declared
  shape implies but that is absent is an error naming the array and the file, never fill values,
  and metadata documents are bounded in size. The arrays' metadata itself is checked against
  format v1 before any chunk is decoded (:func:`lfhcp_data.dataset.format.check_array_metadata`),
  so a decoded chunk is never larger than the format allows.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from functools import cached_property
from pathlib import Path, PurePosixPath
from typing import Any, BinaryIO

import numpy as np
import zarr
from upath import UPath
from zarr.abc.store import ByteRequest
from zarr.core.buffer import Buffer, BufferPrototype
from zarr.storage import WrapperStore

from lfhcp_data.dataset.format import Layout
from lfhcp_data.errors import InputError
from lfhcp_data.layout import DATASET_ZARR
from lfhcp_data.store.arrays import zarr_store
from lfhcp_data.store.location import StorePath, is_remote, list_files, store_path

MAX_METADATA_BYTES = 1 << 20  # a zarr.json of format v1 is a few kB
EMPTY_ENTRY = np.uint64(2**64 - 1)  # a sharding index entry (offset, size) of a chunk that was never written


class DatasetFolder:
    """A dataset folder (a published version or a run's render folder) at a path or fsspec URL, read safely."""

    def __init__(self, url: str | os.PathLike[str] | StorePath):
        self._root, self._pid = store_path(url), os.getpid()
        self.label = str(url).rstrip("/") or "/"

    def __getstate__(self) -> dict[str, Any]:
        return {
            "_root": self._root,
            "_pid": -1,
            "label": self.label,
        }  # the listing is made again where the object lands

    @property
    def root(self) -> StorePath:
        """The folder's path; for a URL, one whose filesystem belongs to this process (a forked loader worker
        must not use its parent's: s3fs refuses, "not fork-safe"), with the same fsspec options."""
        if self._pid != os.getpid():
            if is_remote(self._root):
                self._root = UPath(str(self._root), **self._root.storage_options)
            self._pid = os.getpid()
        return self._root

    @cached_property
    def files(self) -> dict[str, int]:
        """Every file of the folder: POSIX path relative to it -> size; InputError for a link or a special file."""
        if is_remote(self.root):
            return list_files(self.root)
        return _plain_files(Path(self.root), self.label)

    def exists(self, rel: str) -> bool:
        """Whether the folder holds the file ``rel``."""
        return _normal(rel, self.label) in self.files

    def read_bytes(self, rel: str, limit: int) -> bytes:
        """The bytes of file ``rel``, refused when absent from the listing or larger than ``limit``."""
        rel = _normal(rel, self.label)
        size = self.files.get(rel)
        if size is None:
            raise InputError(
                f"{self.label}/{rel}", "file", "missing", "point at a complete dataset, or re-publish it"
            )
        if size > limit:
            raise InputError(
                f"{self.label}/{rel}",
                "file",
                f"{size:,} bytes, more than the {limit:,} a dataset of format v1 holds there",
                "re-publish the dataset; this file was not written by lfhcp-data",
            )
        if is_remote(self.root):
            return (self.root / rel).read_bytes()[: limit + 1]
        return _read_regular(Path(self.root) / rel, limit, f"{self.label}/{rel}")

    def open(self, rel: str) -> BinaryIO:
        """File ``rel`` opened for streaming (to hash it); on disk a regular file opened without following a link."""
        rel = _normal(rel, self.label)
        if rel not in self.files:
            raise InputError(
                f"{self.label}/{rel}", "file", "missing", "point at a complete dataset, or re-publish it"
            )
        if is_remote(self.root):
            return (self.root / rel).open("rb")
        fd = _open_regular(Path(self.root) / rel, f"{self.label}/{rel}")
        return os.fdopen(fd, "rb")

    def read_tail(self, rel: str, n: int) -> bytes:
        """The last ``n`` bytes of file ``rel`` (a shard's index), read like :meth:`read_bytes`."""
        rel = _normal(rel, self.label)
        size = self.files.get(rel)
        if size is None:
            raise InputError(
                f"{self.label}/{rel}", "file", "missing", "point at a complete dataset, or re-publish it"
            )
        if is_remote(self.root):
            return bytes(self.root.fs.cat_file((self.root / rel).path, start=max(0, size - n)))
        fd = _open_regular(Path(self.root) / rel, f"{self.label}/{rel}")
        try:
            return os.pread(fd, n, max(0, size - n))
        finally:
            os.close(fd)

    def group(self) -> zarr.Group:
        """``dataset.zarr`` opened read-only through a GuardedStore."""
        inner = zarr_store(self.root / DATASET_ZARR, read_only=True)
        prefix = f"{DATASET_ZARR}/"
        chunks = {rel[len(prefix) :]: size for rel, size in self.files.items() if rel.startswith(prefix)}
        if "zarr.json" not in chunks:
            raise InputError(
                f"{self.label}/{DATASET_ZARR}/zarr.json",
                "file",
                "missing: no Zarr group here",
                "point at a dataset of format v1",
            )
        store = GuardedStore(inner, chunks, f"{self.label}/{DATASET_ZARR}", local=not is_remote(self.root))
        try:
            return zarr.open_group(store=store, mode="r", zarr_format=3)
        except (ValueError, TypeError, KeyError) as exc:
            raise InputError(
                f"{self.label}/{DATASET_ZARR}/zarr.json",
                "metadata",
                f"not a Zarr v3 group ({exc})",
                "re-publish the dataset",
            ) from None


def shard_of(key: str) -> int | None:
    """The shard index of a shard key (``<array>/c/<i>/0/...``), None for any other key."""
    parts = key.split("/")
    return int(parts[2]) if len(parts) >= 3 and parts[1] == "c" and parts[2].isdigit() else None


def index_bytes(layout: Layout) -> int:
    """Bytes of a shard's index at its end: (offset, size) uint64 per inner chunk, then a CRC-32C."""
    return 16 * (layout.rows_per_shard // layout.rows_per_chunk) + 4


def empty_chunks(data: bytes, layout: Layout, shard: int) -> np.ndarray:
    """Indices (within the shard) of the chunks inside the array's shape that a shard's index
    (``data``: its last ``index_bytes`` bytes) marks as never written: Zarr would read them as fill values."""
    start, stop = layout.shard_rows(shard)
    if len(data) < index_bytes(layout):  # too short to hold its index: every chunk of the shard is lost
        return np.arange(-(-(stop - start) // layout.rows_per_chunk))
    entries = np.frombuffer(data[-index_bytes(layout) : -4], dtype="<u8").reshape(-1, 2)
    inside = -(-(stop - start) // layout.rows_per_chunk)
    return np.flatnonzero((entries[:inside] == EMPTY_ENTRY).all(axis=1))


def missing_chunk_error(label: str, layout: Layout, shard: int, chunk: int) -> InputError:
    """The error for chunk ``chunk`` of shard ``shard`` absent from the shard file ``label``."""
    first = layout.shard_rows(shard)[0] + chunk * layout.rows_per_chunk
    last = min(layout.shard_rows(shard)[1], first + layout.rows_per_chunk) - 1
    return InputError(
        label,
        "chunk",
        f"chunk {chunk} of shard {shard} (sequences {first}..{last}) is missing from its index "
        "(it would read as fill values)",
        "restore the file, or re-publish the dataset; lfhcp-data verify lists every missing one",
    )


def _normal(rel: str, label: str) -> str:
    """``rel`` as a clean relative POSIX path inside the folder, or an InputError."""
    path = PurePosixPath(rel)
    if path.is_absolute() or ".." in path.parts or not path.parts:
        raise InputError(
            f"{label}/{rel}", "path", "leads outside the dataset", "a dataset refers to its own files only"
        )
    return path.as_posix()


def _plain_files(root: Path, label: str) -> dict[str, int]:
    """Every regular file under ``root`` (no link followed) -> size; a link or special file is an InputError."""
    if root.is_symlink():
        raise InputError(label, "folder", "is a symbolic link", "point at the dataset folder itself")
    try:
        return list_files(root)
    except InputError as exc:
        rel = Path(exc.file).relative_to(root).as_posix()
        raise InputError(
            f"{label}/{rel}",
            exc.field,
            exc.problem,
            "a dataset holds plain files only: replace it by the file, or re-publish",
        ) from None


def _open_regular(path: Path, label: str) -> int:
    """A read-only descriptor of the regular file ``path``, never through a symbolic link."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as exc:
        raise InputError(
            label, "file", f"cannot be read ({exc.strerror})", "a dataset holds plain, readable files only"
        ) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise InputError(label, "file", "is not a regular file", "a dataset holds plain files only")
    return fd


def _read_regular(path: Path, limit: int, label: str) -> bytes:
    """Read at most ``limit`` bytes of the regular file ``path``, never through a symbolic link."""
    fd = _open_regular(path, label)
    try:
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:
        raise InputError(
            label,
            "file",
            f"larger than the {limit:,} bytes a dataset of format v1 holds there",
            "re-publish the dataset",
        )
    return data


class GuardedStore(WrapperStore[Any]):
    """A read-only Zarr store over a dataset's ``dataset.zarr`` that refuses what format v1 never holds.

    ``files`` is the listing of the group's folder (key -> size, made without following links). A key
    outside it is missing: for ``zarr.json`` documents Zarr's own handling applies; for a chunk key
    (which Zarr asks for only inside an array's declared shape) it is an InputError, so missing data
    never reads as fill values. A metadata document over MAX_METADATA_BYTES is refused unread.
    """

    def __init__(self, store: Any, files: dict[str, int], label: str, local: bool):
        super().__init__(store)
        self._files, self._label, self._local = files, label, local

    def _check(self, key: str) -> bool:
        """Whether ``key`` may be read: False for an absent metadata document; errors for the rest."""
        key = _normal(key, self._label)
        size = self._files.get(key)
        metadata = key == "zarr.json" or key.endswith("/zarr.json")
        if size is None:
            if metadata:
                return False
            raise InputError(
                f"{self._label}/{key}",
                "chunk",
                "missing although the array's shape includes it (it would read as fill values)",
                "restore the file, or re-publish the dataset; lfhcp-data verify lists every missing one",
            )
        if metadata and size > MAX_METADATA_BYTES:
            raise InputError(
                f"{self._label}/{key}",
                "metadata",
                f"{size:,} bytes, more than the {MAX_METADATA_BYTES:,} any format v1 document takes",
                "re-publish the dataset",
            )
        if self._local:
            mode = (Path(self._store.root) / key).lstat().st_mode
            if not stat.S_ISREG(mode):
                raise InputError(
                    f"{self._label}/{key}", "file", "is not a plain file any more", "re-publish the dataset"
                )
        return True

    async def get(
        self, key: str, prototype: BufferPrototype, byte_range: ByteRequest | None = None
    ) -> Buffer | None:
        if not self._check(key):
            return None
        return await self._store.get(key, prototype, byte_range)

    async def get_partial_values(
        self, prototype: BufferPrototype, key_ranges: Iterable[tuple[str, ByteRequest | None]]
    ) -> list[Buffer | None]:
        ranges = list(key_ranges)
        readable = [self._check(key) for key, _ in ranges]
        values = await self._store.get_partial_values(
            prototype, [kr for kr, ok in zip(ranges, readable) if ok]
        )
        found = iter(values)
        return [next(found) if ok else None for ok in readable]
