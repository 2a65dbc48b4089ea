"""One writer per run: an advisory ``flock`` on ``<run>/.lock`` on disk, a lease object for a run at a URL.

On disk the kernel drops a ``flock`` when its holder dies, so a killed run never blocks the next.
An object store has no locks, so a run at a URL holds a **lease**: the object ``<run>/.lock``
(JSON: the owner's host, process and a random token, and the time the lease expires), created
with a conditional write (S3 ``If-None-Match: *``; ``mode="create"`` on fsspec filesystems that
support it) so that of two writers on any two machines exactly one gets it. The holder renews
the lease every third of its length from a background thread, each renewal conditional on the
object being the one it last wrote (S3 ``If-Match`` on its ETag; elsewhere the bytes are read back
and compared). A writer killed without releasing leaves a lease that the next one takes over once
it has expired. A holder that fails to renew (another writer took over an expired lease, the
store became unreachable) loses it: :meth:`RunLock.check` then raises, and the runner checks
before every stage it commits.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import socket
import threading
import time
import uuid
from pathlib import Path
from types import TracebackType
from typing import Any

from lfhcp_data.errors import StageError
from lfhcp_data.layout import LOCK, RUN_PIPELINE
from lfhcp_data.store.location import StorePath, is_remote, store_path

LEASE_S = 60.0  # how long a URL run's lease lasts without renewal (a killed writer blocks at most this long)


class RunLock:
    """Exclusive lock on a run store; waits up to ``wait_s`` then fails naming the holder."""

    def __init__(self, run_dir: StorePath | str, wait_s: float = 0.0, lease_s: float = LEASE_S):
        self.run_dir = store_path(run_dir)
        self.path = self.run_dir / LOCK
        self.wait_s, self.lease_s = wait_s, lease_s
        self._fd: int | None = None
        self._lease: _Lease | None = None
        self._created = (
            False  # whether entering created the run folder (then an empty one is removed on exit)
        )

    def __enter__(self) -> RunLock:
        self._created = not self.run_dir.exists()
        run_dir = self.run_dir
        if is_remote(run_dir):
            self._lease = _Lease(run_dir / LOCK, self.lease_s)
            self._lease.acquire(self.wait_s, str(run_dir))
        else:
            self._fd = _flock(run_dir / LOCK, self.wait_s, str(run_dir))
        return self

    def check(self) -> None:
        """Raise if this process no longer holds the run (a URL lease that could not be renewed)."""
        if self._lease is not None and self._lease.lost is not None:
            raise StageError(
                f"{self.run_dir}: lock: this process lost its lease on the run ({self._lease.lost}), so another writer may own it now. "
                "Fix: check which process writes the run (lfhcp-data status), then run the command again"
            )

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._lease is not None:
            self._lease.release()
            self._lease = None
        run_dir = self.run_dir
        if self._fd is not None and not is_remote(run_dir):
            os.ftruncate(self._fd, 0)
            if self._created and {p.name for p in run_dir.iterdir()} <= {LOCK, RUN_PIPELINE}:
                shutil.rmtree(
                    run_dir
                )  # a run this command created and wrote nothing into: leave no .lock-only folder
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def _flock(path: Path, wait_s: float, label: str) -> int:
    """An exclusively flocked descriptor of ``path`` holding this PID, waiting up to ``wait_s``."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except IsADirectoryError:
        raise StageError(
            f"{path}: lock: is a directory, not the run's lock file. Fix: remove it (rmdir {path}); lfhcp-data creates the file itself"
        ) from None
    except OSError as exc:
        raise StageError(
            f"{path}: lock: cannot be opened ({exc.strerror}). Fix: make {path.parent} writable, or use another --run"
        ) from None
    deadline = time.monotonic() + wait_s
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            if time.monotonic() >= deadline:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise StageError(
                    f"{label}: lock: run directory is in use by process {holder}. "
                    "Fix: wait for it to finish (or pass --wait SECONDS), or use another --run"
                ) from None
            time.sleep(0.2)
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    return fd


class _Lease:
    """A renewable lease object on an fsspec filesystem (see the module notes)."""

    def __init__(self, path: Any, lease_s: float):
        self.path, self.lease_s = path, lease_s
        self.fs, self.key = path.fs, path.path
        self.owner = {"host": socket.gethostname(), "pid": os.getpid(), "token": uuid.uuid4().hex}
        self.lost: str | None = None
        self._written: bytes | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _payload(self) -> bytes:
        return json.dumps({**self.owner, "expires_at": time.time() + self.lease_s}, sort_keys=True).encode()

    def acquire(self, wait_s: float, label: str) -> None:
        deadline = time.monotonic() + wait_s
        while True:
            data = self._payload()
            if _create(self.fs, self.key, data):
                break
            current = _read(self.fs, self.key)
            holder = _parse(current[0]) if current else None
            if (
                current is not None
                and holder is not None
                and holder.get("expires_at", 0) < time.time()
                and _replace(self.fs, self.key, current, data)
            ):
                break  # took over a lease its writer (killed) let expire
            if time.monotonic() >= deadline:
                who = (
                    f"host {holder.get('host')} process {holder.get('pid')}"
                    if holder
                    else "an unreadable lease"
                )
                until = (
                    f", lease valid until {time.strftime('%H:%M:%S', time.localtime(holder['expires_at']))}"
                    if holder and "expires_at" in holder
                    else ""
                )
                raise StageError(
                    f"{label}: lock: run is in use by {who}{until}. Fix: wait for it to finish (or pass --wait SECONDS; a killed "
                    f"writer's lease expires within {self.lease_s:.0f} s), or use another --run"
                )
            time.sleep(min(1.0, max(0.05, self.lease_s / 10)))
        self._written = data
        self._thread = threading.Thread(target=self._renew, name="lfhcp-lease", daemon=True)
        self._thread.start()

    def _renew(self) -> None:
        while not self._stop.wait(self.lease_s / 3):
            data = self._payload()
            current = _read(self.fs, self.key)
            if (
                current is None
                or current[0] != self._written
                or not _replace(self.fs, self.key, current, data)
            ):
                self.lost = "the lease object changed or vanished"
                return
            self._written = data

    def release(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        current = _read(self.fs, self.key)
        if current is not None and current[0] == self._written:
            self.fs.rm_file(self.key)


def _create(fs: Any, key: str, data: bytes) -> bool:
    """Write ``data`` to ``key`` only if nothing is there; whether it was written."""
    try:
        fs.pipe_file(key, data, mode="create")
    except FileExistsError:
        return False
    except OSError as exc:
        if exc.errno == errno.EINVAL:  # S3's PreconditionFailed as some s3fs versions raise it
            return False
        raise
    return True


def _read(fs: Any, key: str) -> tuple[bytes, str | None] | None:
    """The bytes at ``key`` and their ETag (None where the store has none), or None if absent."""
    fs.invalidate_cache(key)
    try:
        info = fs.info(key)
        return fs.cat_file(key), info.get("ETag")
    except FileNotFoundError:
        return None


def _replace(fs: Any, key: str, current: tuple[bytes, str | None], data: bytes) -> bool:
    """Overwrite ``key`` with ``data`` if it still holds ``current``; whether it did."""
    data_then, etag = current
    protocols = fs.protocol if isinstance(fs.protocol, (tuple, list)) else (fs.protocol,)
    if etag is not None and "s3" in protocols:
        try:
            fs.pipe_file(key, data, IfMatch=etag)
        except (FileExistsError, OSError):
            return False
        return True
    again = _read(fs, key)  # no conditional overwrite here: read back, compare, write (a narrow race)
    if again is None or again[0] != data_then:
        return False
    fs.pipe_file(key, data)
    return True


def _parse(data: bytes) -> dict[str, Any] | None:
    try:
        value = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return value if isinstance(value, dict) else None
