"""Write-then-rename helpers: a reader sees a whole file or folder, or nothing.

On disk a file is written to a hidden temporary sibling, fsynced and renamed onto its name. On an
object store (s3, gs, az, memory) one whole-object write is already atomic, so the object is
written straight to its key; on any other fsspec filesystem it is written to a temporary key and
moved. A folder (a Zarr group) is built in a temporary folder on disk and renamed, or, for a URL,
built in a local temporary folder and uploaded file by file: an object store has no atomic folder
rename, and a stage's completion marker, written last, is what says that its files are whole.
"""

from __future__ import annotations

import errno
import os
import shutil
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path, PurePosixPath
from typing import overload

from upath import UPath

from lfhcp_data.layout import TMP_PREFIX
from lfhcp_data.store.location import OBJECT_STORES, StorePath, is_remote, list_files


@overload
def tmp_sibling(path: Path, within: Path | None = None) -> Path: ...
@overload
def tmp_sibling(path: UPath, within: UPath | None = None) -> UPath: ...
@overload
def tmp_sibling(path: StorePath, within: StorePath | None = None) -> StorePath: ...
def tmp_sibling(path: StorePath, within: StorePath | None = None) -> StorePath:
    """A hidden temporary name for ``path``, unique to this host and process (a shared store has many).

    Next to ``path`` by default; directly inside ``within`` (a folder above ``path``) if given, named
    after ``path``'s place below it (``a/b/c`` -> ``.tmp-<host>-<pid>-a_b_c``).
    """
    prefix = f"{TMP_PREFIX}{socket.gethostname()}-{os.getpid()}-"
    if within is None:
        return path.with_name(prefix + path.name)
    below = PurePosixPath(path.as_posix()).relative_to(PurePosixPath(within.as_posix()))
    return within / (prefix + below.as_posix().replace("/", "_"))


def fsync_dir(folder: Path) -> None:
    """Make a rename inside ``folder`` durable (local disk only)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove(path: StorePath) -> None:
    """Delete a file or folder if it exists."""
    if is_remote(path):
        if path.exists():
            path.fs.rm(path.path, recursive=True)
    elif path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def write_bytes(
    path: StorePath, data: bytes, scratch: StorePath | None = None, within: StorePath | None = None
) -> None:
    """Atomically replace ``path`` with ``data`` (on disk: fsynced before the rename; parents created).

    ``scratch`` is the temporary the bytes go to before the rename (default ``tmp_sibling(path)``;
    on the same filesystem as ``path``). An object store needs none: there the object is written
    straight to its key. ``within``: on disk, missing parents are made only below this folder, and
    FileNotFoundError is raised when it is gone (a moved run is never recreated at its old path).
    """
    if is_remote(path):
        if path.protocol in OBJECT_STORES:
            path.fs.pipe_file(path.path, data)
        else:
            remote_tmp = scratch if scratch is not None and is_remote(scratch) else tmp_sibling(path)
            path.fs.pipe_file(remote_tmp.path, data)
            path.fs.mv(remote_tmp.path, path.path)
        return
    if within is None or is_remote(within):
        path.parent.mkdir(parents=True, exist_ok=True)
    else:
        _make_parents_below(within, path.parent)
    tmp = scratch if scratch is not None and not is_remote(scratch) else tmp_sibling(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        remove(tmp)
        raise
    fsync_dir(path.parent)


def _make_parents_below(root: Path, folder: Path) -> None:
    """Make ``folder`` and its missing parents up to the existing ``root``, one level at a time, so that a
    ``root`` removed or moved meanwhile raises FileNotFoundError instead of being made again."""
    if not root.is_dir():
        raise FileNotFoundError(errno.ENOENT, "folder gone", str(root))
    level = root
    for part in folder.relative_to(root).parts:
        level = level / part
        level.mkdir(exist_ok=True)


def write_text(path: StorePath, text: str) -> None:
    """Atomically replace ``path`` with UTF-8 ``text``."""
    write_bytes(path, text.encode("utf-8"))


@contextmanager
def staged_path(path: StorePath) -> Iterator[Path]:
    """Yield a local temporary path to build a file or folder in; put it onto ``path`` on success.

    On an exception the temporary is removed and ``path`` is untouched.
    """
    if is_remote(path):
        with tempfile.TemporaryDirectory(prefix=TMP_PREFIX) as scratch:
            tmp = Path(scratch) / path.name
            yield tmp
            remove(path)
            if tmp.is_dir():
                for rel in sorted(list_files(tmp)):
                    write_bytes(path / rel, (tmp / rel).read_bytes())
            else:
                write_bytes(path, tmp.read_bytes())
        return
    tmp = tmp_sibling(path)
    remove(tmp)
    try:
        yield tmp
    except BaseException:
        remove(tmp)
        raise
    if path.exists() and path.is_dir():
        remove(path)
    os.replace(tmp, path)
    fsync_dir(path.parent)


def clean_temporaries(folder: StorePath) -> None:
    """Remove leftovers of killed writers (``.tmp-*`` files and folders) directly inside ``folder``."""
    if is_remote(folder):
        for name in folder.fs.glob(f"{folder.path.rstrip('/')}/{TMP_PREFIX}*"):
            folder.fs.rm(name, recursive=True)
    elif folder.is_dir():
        for p in folder.glob(f"{TMP_PREFIX}*"):
            remove(p)
