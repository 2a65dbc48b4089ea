"""What an odometry source format is, and the registry of them.

A :class:`SourceFormat` says which paths it reads (``matches``) and reads one into an
:class:`~lfhcp_data.sources.odometry.Odometry` on the ingest clock (``read``; bad data is an
InputError naming the file, the field and the row). :data:`SOURCES` names the formats: the
built-ins (``pickle``, ``parquet``, ``csv``, ``rosbag``) and every format a distribution registers
in the entry-point group ``lfhcp_data.sources``. A source is read by the first format that matches
it, built-ins first, or by the one ``ingest.source_format`` names.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from lfhcp_data.errors import InputError
from lfhcp_data.registry import Registry

if TYPE_CHECKING:
    from lfhcp_data.config.ingest import IngestConfig
    from lfhcp_data.sources.odometry import Odometry


@dataclass(frozen=True)
class SourceFormat:
    """An odometry format: ``matches(path)`` says whether it reads ``path``, ``read(path, config)`` reads it."""

    read: Callable[[Path, IngestConfig], Odometry]
    matches: Callable[[Path], bool]
    description: str


def has_suffix(*suffixes: str) -> Callable[[Path], bool]:
    """A ``matches`` for files with one of ``suffixes`` (compared in lower case)."""
    wanted = {s.lower() for s in suffixes}
    return lambda path: path.is_file() and path.suffix.lower() in wanted


SOURCES: Registry[SourceFormat] = Registry("odometry format", "lfhcp_data.sources")
SOURCES.register("pickle", "lfhcp_data.sources.pickle:PICKLE")
SOURCES.register("parquet", "lfhcp_data.sources.tabular:PARQUET")
SOURCES.register("csv", "lfhcp_data.sources.tabular:CSV")
SOURCES.register("rosbag", "lfhcp_data.sources.rosbag:ROSBAG")


def load_format(name: str) -> SourceFormat:
    """The format a registered name or an import path stands for, checked to be one."""
    found = SOURCES.load(name)
    if not isinstance(found, SourceFormat):
        raise InputError(
            name,
            "ingest.source_format",
            f"{SOURCES.path(name)} is a {type(found).__name__}, not a SourceFormat",
            "register an lfhcp_data.sources.formats.SourceFormat",
        )
    return found


def format_of(path: Path, name: str | None, accepted: str) -> str:
    """The name (or import path) of the format that reads ``path``: ``name`` when given, else the
    first registered format that matches it; ``accepted`` describes the built-in kinds for errors."""
    if name is not None:
        load_format(name)
        return name
    for candidate in SOURCES.names():
        if load_format(candidate).matches(path):
            return candidate
    kind = (
        "is a directory without metadata.yaml, and no other format reads it"
        if path.is_dir()
        else f"unknown kind of file ({path.suffix.lower() or 'no suffix'})"
    )
    raise InputError(
        str(path),
        "source",
        kind,
        f"give one of: {accepted}; or name a format with --source-format ({', '.join(SOURCES.names())})",
    )
