"""Where a run store lives: a local folder, or any fsspec URL every worker can reach (``s3://bucket/run``).

A local folder is a plain :class:`pathlib.Path`; a URL is a :class:`upath.UPath`, which has the
same interface over an fsspec filesystem and carries its ``storage_options`` (an endpoint,
credentials) into every path derived from it and into every Dask task it is pickled into. The
store's modules take either (``StorePath``) and branch only where the two really differ: renames,
fsyncs and empty folders exist on disk, not on an object store, where one whole-object write is
already atomic. ``file://`` (and ``local://``) URLs are local folders.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeAlias

from upath import UPath

from ..errors import InputError

StorePath: TypeAlias = Path | UPath
#: Filesystems on which a single write of a whole object is atomic (readers see all of it or none).
OBJECT_STORES = frozenset({"s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "memory"})
#: fsspec protocols of the local disk: paths with these are plain ``Path`` objects.
LOCAL_PROTOCOLS = frozenset({"", "file", "local"})


def store_path(where: str | os.PathLike[str] | StorePath, storage_options: Mapping[str, Any] | None = None) -> StorePath:
    """A local path or fsspec URL as a StorePath: ``Path`` on disk, ``UPath`` elsewhere.

    ``file://`` and ``local://`` URLs, given as text or as a ``UPath``, are local folders.
    ``storage_options`` go to the URL's filesystem; given with a ``UPath`` they are added to (and
    override) the ones it carries. A local path has none, so there they are ignored.
    """
    if isinstance(where, UPath) and is_remote(where):  # a local UPath (PosixUPath) is a Path already
        if where.protocol in LOCAL_PROTOCOLS:
            return Path(where.path)
        return UPath(where, **storage_options) if storage_options else where
    text = os.fspath(where)
    if "://" not in text or text.startswith("file://"):
        return Path(text.removeprefix("file://"))
    try:
        path = UPath(text, **dict(storage_options or {}))
    except (ValueError, ImportError) as exc:
        raise InputError(text, "url", f"no fsspec filesystem for it ({exc})", "give a folder, or a URL whose fsspec package is installed (s3://: pip install 'lfhcp-data[s3]')") from None
    return Path(path.path) if path.protocol in LOCAL_PROTOCOLS else path


def is_remote(path: StorePath) -> bool:
    """Whether ``path`` is on an fsspec filesystem other than the local disk."""
    return not isinstance(path, Path)


def storage_options_of(path: StorePath) -> dict[str, Any]:
    """The fsspec options a URL path carries (none for a local one)."""
    return dict(path.storage_options) if is_remote(path) else {}


def make_dirs(path: StorePath) -> None:
    """Create a folder and its parents on disk; nothing on an object store, whose folders are key prefixes."""
    if not is_remote(path):
        path.mkdir(parents=True, exist_ok=True)


def list_files(folder: StorePath) -> dict[str, int]:
    """Every file under ``folder``, recursively: POSIX path relative to it -> size in bytes. Empty if absent."""
    if not is_remote(folder):
        if not folder.is_dir():
            return {}
        return {p.relative_to(folder).as_posix(): p.stat().st_size for p in folder.rglob("*") if p.is_file()}
    root = folder.path.rstrip("/")
    if not folder.fs.exists(root):
        return {}
    found = folder.fs.find(root, detail=True)
    return {name[len(root) + 1:]: int(info["size"]) for name, info in found.items() if info["type"] == "file" and name.startswith(root + "/")}
