"""The guard a task carries when it writes into a stage folder, so a stale writer never commits."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

from lfhcp_data.errors import StageError
from lfhcp_data.layout import BUILDING

if TYPE_CHECKING:
    from lfhcp_data.store.location import StorePath


T = TypeVar("T")


class StaleWriteError(StageError):
    """A task tried to write into a stage folder that is now being built for another fingerprint."""


@dataclass(frozen=True)
class BuildGuard:
    """What a task writing into a stage folder carries: the folder and the fingerprint it was started for.

    A worker calls :meth:`check` just before it renames an output into place, so a task left running
    by a killed run (whose workers should have died with it) can never commit into the folder once
    another run has begun it for another fingerprint.
    """

    folder: StorePath
    fingerprint: str

    def check(self) -> None:
        """Raise StaleWriteError unless the folder is still being built for this fingerprint."""
        try:
            current = (self.folder / BUILDING).read_text().strip()
        except (FileNotFoundError, NotADirectoryError):
            current = None
        if current is None:
            raise StaleWriteError(
                f"{self.folder}: folder: gone while a task wrote into it (the run was moved or deleted); its output was discarded. "
                "Fix: keep a run folder in place while a command works on it, then run the same command on it where it is now"
            )
        if current != self.fingerprint:
            raise StaleWriteError(
                f"{self.folder}: build: a task started for fingerprint {self.fingerprint[:12]} found the folder being built for "
                f"{current[:12]} by a newer command; its output was discarded. Fix: nothing, unless this is the newer command: then run it again"
            )

    def run(self, work: Callable[[], T]) -> T:
        """``work()``; when it fails, :meth:`check` first, so that a run moved or deleted under a task is
        reported as that, not as the input file it made vanish (which re-running could not fix)."""
        try:
            return work()
        except Exception:
            self.check()
            raise
