"""Odometry sources: every reader turns one recording into a validated, uniform :class:`Odometry`.

:func:`read_source` picks the reader from the source's name; readers never write files.
"""

from __future__ import annotations

from pathlib import Path

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.sources.odometry import ODOMETRY_COLUMNS, ODOMETRY_SCHEMA, Odometry, from_table, to_table
from lfhcp_data.sources.pickle import read_pickle
from lfhcp_data.sources.rosbag import ROS1_SUFFIX, ROS2_SUFFIXES, is_ros2_directory, read_rosbag
from lfhcp_data.sources.synthetic import SYNTHETIC_SOURCE, read_synthetic
from lfhcp_data.sources.tabular import read_csv, read_parquet

__all__ = ["ACCEPTED_KINDS", "ODOMETRY_COLUMNS", "ODOMETRY_SCHEMA", "Odometry", "from_table", "read_source", "to_table"]

PICKLE_SUFFIXES: tuple[str, ...] = (".p", ".pkl", ".pickle")
ACCEPTED_KINDS = (
    "'synthetic'; a pickle (.p, .pkl, .pickle); Parquet (.parquet); CSV (.csv); a ROS 1 bag (.bag); "
    "a ROS 2 bag directory (with metadata.yaml) or storage file (.db3, .mcap)"
)


def read_source(source: str | Path, config: IngestConfig) -> Odometry:
    """Read one odometry source onto the uniform ``config.rate_hz`` clock.

    ``source`` is ``"synthetic"`` (the simulated robot of ``config.synthetic``) or a path whose
    suffix (or, for a directory, ``metadata.yaml``) picks the reader. Raises InputError for a
    missing path, an unknown kind, or bad data.
    """
    if str(source) == SYNTHETIC_SOURCE:
        return read_synthetic(config)
    path = Path(source)
    suffix = path.suffix.lower()
    if path.is_dir():
        if is_ros2_directory(path):
            return read_rosbag(path, config)
        raise InputError(str(path), "source", "is a directory without metadata.yaml", f"give one of: {ACCEPTED_KINDS}")
    if not path.exists():
        raise InputError(str(path), "source", "does not exist", f"give an existing file, or one of: {ACCEPTED_KINDS}")
    if suffix in PICKLE_SUFFIXES:
        return read_pickle(path, config)
    if suffix == ".parquet":
        return read_parquet(path, config)
    if suffix == ".csv":
        return read_csv(path, config)
    if path.suffix == ROS1_SUFFIX or path.suffix in ROS2_SUFFIXES:  # rosbags matches these exactly
        return read_rosbag(path, config)
    kind = f"unknown kind of file ({suffix or 'no suffix'})"
    raise InputError(str(path), "source", kind, f"give one of: {ACCEPTED_KINDS}")
