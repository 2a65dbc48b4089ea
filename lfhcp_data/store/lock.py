"""One writer per run: an advisory ``flock`` on ``<run>/.lock``, or, for a run on a URL, on a local lock file named after it.

An object store has no locks, so a run at a URL is locked on the machine that drives it, under
``$XDG_CACHE_HOME/lfhcp-data/locks/`` (``~/.cache`` by default): two commands on that machine
never write one run at once. Two drivers on different machines are not detected; one run has one
driver (its workers write only the shards their tasks name, which is safe).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import time
from pathlib import Path
from types import TracebackType

from ..errors import StageError
from .location import StorePath, is_remote, store_path
from .paths import LOCK


def lock_file(run_dir: StorePath) -> Path:
    """The file whose flock guards ``run_dir``: inside it on disk, in the local cache for a URL."""
    if not is_remote(run_dir):
        return run_dir / LOCK
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "lfhcp-data" / "locks" / f"{hashlib.sha256(str(run_dir).encode()).hexdigest()[:32]}{LOCK}"


class RunLock:
    """Exclusive lock on a run store; waits up to ``wait_s`` then fails naming the holder."""

    def __init__(self, run_dir: StorePath | str, wait_s: float = 0.0):
        self.run_dir = run_dir = store_path(run_dir)
        self.path = lock_file(run_dir)
        self.wait_s = wait_s
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + self.wait_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
                    os.close(fd)
                    raise StageError(
                        f"{self.run_dir}: run directory is in use by process {holder}. "
                        "Fix: wait for it to finish (or pass --wait SECONDS), or use another --run"
                    ) from None
                time.sleep(0.2)
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
