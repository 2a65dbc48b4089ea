"""Write-then-rename helpers: a reader sees a whole file or folder, or nothing."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .paths import TMP_PREFIX


def tmp_sibling(path: Path) -> Path:
    """A hidden temporary name next to ``path``, unique to this process."""
    return path.with_name(f"{TMP_PREFIX}{os.getpid()}-{path.name}")


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove(path: Path) -> None:
    """Delete a file or folder if it exists."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def write_bytes(path: Path, data: bytes) -> None:
    """Atomically replace ``path`` with ``data`` (fsynced before the rename)."""
    tmp = tmp_sibling(path)
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def write_text(path: Path, text: str) -> None:
    """Atomically replace ``path`` with UTF-8 ``text``."""
    write_bytes(path, text.encode("utf-8"))


@contextmanager
def staged_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path to build a file or folder in; rename it onto ``path`` on success.

    On an exception the temporary is removed and ``path`` is untouched.
    """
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
    _fsync_dir(path.parent)


def clean_temporaries(folder: Path) -> None:
    """Remove leftovers of killed writers (``.tmp-*``) directly inside ``folder``."""
    if folder.is_dir():
        for p in folder.glob(f"{TMP_PREFIX}*"):
            remove(p)
