"""Odometry sources: every reader turns one recording into a validated, uniform :class:`Odometry`.

:func:`read_source` reads one source with the format ``ingest.source_format`` names, or the first
registered format that matches it (:mod:`.formats`: pickle, Parquet, CSV, ROS bags, and any
format a distribution registers); readers never write files.
"""

from __future__ import annotations

from pathlib import Path

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.sources.formats import SOURCES, SourceFormat, format_of, load_format
from lfhcp_data.sources.odometry import ODOMETRY_COLUMNS, ODOMETRY_SCHEMA, Odometry, from_table, to_table
from lfhcp_data.sources.synthetic import SYNTHETIC_SOURCE, read_synthetic

__all__ = [
    "ACCEPTED_KINDS",
    "ODOMETRY_COLUMNS",
    "ODOMETRY_SCHEMA",
    "SOURCES",
    "Odometry",
    "SourceFormat",
    "from_table",
    "read_source",
    "source_format",
    "to_table",
]

ACCEPTED_KINDS = (
    "'synthetic'; a pickle (.p, .pkl, .pickle); Parquet (.parquet); CSV (.csv); a ROS 1 bag (.bag); "
    "a ROS 2 bag directory (with metadata.yaml) or storage file (.db3, .mcap)"
)


def source_format(source: str | Path, config: IngestConfig) -> str | None:
    """The format that reads ``source`` (a registered name or import path); None for ``synthetic``.
    Raises InputError for a missing path or one no format reads."""
    if str(source) == SYNTHETIC_SOURCE:
        return None
    path = Path(source)
    if not path.exists():
        raise InputError(
            str(path), "source", "does not exist", f"give an existing file, or one of: {ACCEPTED_KINDS}"
        )
    return format_of(path, config.source_format, ACCEPTED_KINDS)


def read_source(source: str | Path, config: IngestConfig) -> Odometry:
    """Read one odometry source onto the uniform ``config.rate_hz`` clock.

    ``source`` is ``"synthetic"`` (the simulated robot of ``config.synthetic``) or a path, read by
    :func:`source_format`'s format. Raises InputError for a missing path, an unknown kind, or bad data.
    """
    name = source_format(source, config)
    if name is None:
        return read_synthetic(config)
    return load_format(name).read(Path(source), config)
