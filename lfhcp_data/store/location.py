"""Where a run store lives: a local folder, or any fsspec URL every worker can reach (``s3://bucket/run``).

A local folder is a plain :class:`pathlib.Path`; a URL is a :class:`upath.UPath`, which has the
same interface over an fsspec filesystem. Its ``storage_options`` (an endpoint, credentials) live
in fsspec's configuration, never in the path (:func:`configure_storage`), so paths travel into
tasks and manifests without secrets. The
store's modules take either (``StorePath``) and branch only where the two really differ: renames,
fsyncs and empty folders exist on disk, not on an object store, where one whole-object write is
already atomic. ``file://`` (and ``local://``) URLs are local folders.
"""

from __future__ import annotations

import json
import os
import posixpath
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeAlias

import fsspec.config
from typing_extensions import TypeIs
from upath import UPath

from lfhcp_data.errors import InputError
from lfhcp_data.layout import DATASET_JSON

StorePath: TypeAlias = Path | UPath
#: Filesystems on which a single write of a whole object is atomic (readers see all of it or none).
OBJECT_STORES = frozenset({"s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "memory"})
#: fsspec protocols of the local disk: paths with these are plain ``Path`` objects.
LOCAL_PROTOCOLS = frozenset({"", "file", "local"})


def store_path(
    where: str | os.PathLike[str] | StorePath, storage_options: Mapping[str, Any] | None = None
) -> StorePath:
    """A local path or fsspec URL as a StorePath: ``Path`` on disk, ``UPath`` elsewhere.

    ``file://`` and ``local://`` URLs, given as text or as a ``UPath``, are local folders.
    ``storage_options`` are registered for the URL's filesystem (:func:`configure_storage`) rather
    than carried by the path, so a path pickled into a task or written into a manifest never holds
    a credential. A local path has none, so there they are ignored.
    """
    if isinstance(where, UPath) and is_remote(where):  # a local UPath (PosixUPath) is a Path already
        if where.protocol in LOCAL_PROTOCOLS:
            return Path(where.path)
        configure_storage(str(where), storage_options or {})
        return where
    text = os.fspath(where)
    if "://" not in text or text.startswith("file://"):
        return Path(text.removeprefix("file://"))
    configure_storage(text, storage_options or {})
    try:
        path = UPath(text)
    except (ValueError, ImportError) as exc:
        raise InputError(
            text,
            "url",
            f"no fsspec filesystem for it ({exc})",
            "give a folder, or a URL whose fsspec package is installed (s3://: pip install 'lfhcp-data[s3]')",
        ) from None
    return Path(path.path) if path.protocol in LOCAL_PROTOCOLS else path


def configure_storage(url: str, storage_options: Mapping[str, Any]) -> None:
    """Make ``storage_options`` the defaults of ``url``'s fsspec protocol, here and in every process started from here.

    They go into fsspec's configuration (``fsspec.config.conf[protocol]``), which every filesystem
    of that protocol reads when it is created, and into the environment as ``FSSPEC_<PROTOCOL>``
    (JSON), which fsspec reads when it loads in a worker process (a local pool or a Dask
    LocalCluster inherits it). Workers of a remote cluster need the same variable, or an fsspec
    configuration file, of their own (docs/cluster.md). Options set earlier for the protocol are
    kept unless a key is given again.
    """
    protocol = url.split("://", 1)[0].lower() if "://" in url else ""
    if not storage_options or protocol in LOCAL_PROTOCOLS:
        return
    merged = {**fsspec.config.conf.get(protocol, {}), **storage_options}
    fsspec.config.conf[protocol] = merged
    os.environ[f"FSSPEC_{protocol.upper()}"] = json.dumps(merged)


def is_remote(path: StorePath) -> TypeIs[UPath]:
    """Whether ``path`` is on an fsspec filesystem other than the local disk."""
    return not isinstance(path, Path)


def resolved(path: StorePath) -> StorePath:
    """``path`` as the place it names: on disk with links followed and ``..`` removed (``os.path.realpath``,
    also for a path that does not exist yet), at a URL with ``.`` and ``..`` segments folded; two
    spellings of one place compare equal."""
    if not is_remote(path):
        return Path(os.path.realpath(path))
    folded = posixpath.normpath("/" + path.path.lstrip("/"))
    return UPath(f"{path.protocol}://{folded.lstrip('/')}")


def parents_of(path: StorePath) -> list[StorePath]:
    """The folders that hold ``path``, innermost first, after :func:`resolved` (the root excluded)."""
    place = resolved(path)
    return [
        parent
        for parent in place.parents
        if str(parent).rstrip("/") not in ("", ".") and not str(parent).rstrip("/").endswith(":")
    ]


def refuse_inside_published(path: StorePath, field: str = "folder") -> None:
    """Refuse ``path`` (named ``field`` in the error) when it lies in a published dataset version (a
    folder holding ``dataset.json``), itself included, however it is spelled (links, ``..``): a
    published version is immutable, and only ``publish`` writes one."""
    for folder in (resolved(path), *parents_of(path)):
        if (folder / DATASET_JSON).is_file():
            raise InputError(
                str(path),
                field,
                f"lies inside the published dataset version {folder}",
                "write outside it: a published version is never changed, only published anew",
            )


def make_dirs(path: StorePath) -> None:
    """Create a folder and its parents on disk; nothing on an object store, whose folders are key prefixes."""
    if not is_remote(path):
        path.mkdir(parents=True, exist_ok=True)


def list_files(folder: StorePath) -> dict[str, int]:
    """Every file under ``folder``, recursively: POSIX path relative to it -> size in bytes. Empty if absent.

    On disk no link is followed: a symbolic link or a special file (device, pipe, socket) inside the
    folder is an InputError naming it, so nothing that lists a run or a dataset reads outside it.
    """
    if not is_remote(folder):
        if not folder.is_dir():
            return {}
        found: dict[str, int] = {}
        for parent, dirs, names in os.walk(folder, followlinks=False):
            for name in [*dirs, *names]:
                path = Path(parent) / name
                info = path.lstat()
                if stat.S_ISREG(info.st_mode):
                    found[path.relative_to(folder).as_posix()] = info.st_size
                elif not stat.S_ISDIR(info.st_mode):
                    kind = (
                        "a symbolic link"
                        if stat.S_ISLNK(info.st_mode)
                        else "a special file (device, pipe or socket)"
                    )
                    raise InputError(
                        str(path),
                        "file",
                        f"is {kind}; a run store and a dataset hold plain files only",
                        "replace it by the file it stands for, or remove it",
                    )
        return found
    root = folder.path.rstrip("/")
    if not folder.fs.exists(root):
        return {}
    found_remote = folder.fs.find(root, detail=True)
    return {
        name[len(root) + 1 :]: int(info["size"])
        for name, info in found_remote.items()
        if info["type"] == "file" and name.startswith(root + "/")
    }
