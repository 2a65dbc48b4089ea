"""What an export did: where it went, how much it holds, and what it wrote or found finished."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pyarrow as pa

from lfhcp_data.dataset.info import DatasetInfo
from lfhcp_data.version import __version__


@dataclass(frozen=True)
class ExportSummary:
    """The result of ``export_dataset``.

    ``status`` is ``exported`` (written from scratch), ``resumed`` (finished files of an interrupted
    run were kept) or ``unchanged`` (the destination already held this complete export).
    ``episodes`` counts sequences, ``frames`` their scans (47 each); ``splits`` maps each split to
    its [start, stop) range of exported sequences; ``written`` and ``reused`` count files.
    """

    dest: str
    format: str
    status: str
    episodes: int
    frames: int
    splits: dict[str, tuple[int, int]]
    files: int
    written: int
    reused: int


def identity(fmt: str, info: DatasetInfo, options: dict[str, Any]) -> dict[str, Any]:
    """What makes an export's bytes: format, source content, options and the writing libraries' versions."""
    return {
        "format": fmt,
        "source_version": info.version,
        "source_fingerprint": info.fingerprint,
        "options": options,
        "lfhcp_data": __version__,
        "pyarrow": pa.__version__,
    }
