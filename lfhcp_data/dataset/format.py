"""Dataset format v1 (docs/method.md section 9): names, array specs, table schemas, version checks.

A published version (and, minus ``dataset.json``, ``README.md`` and ``report.html``, a run's
``render/`` folder) is one folder or fsspec URL holding::

    dataset.json        DatasetInfo (see info.py); written last: its presence means "complete"
    dataset.zarr/       Zarr v3 group, axis 0 = sequence (one window x one sample), ARRAYS below
    samples.parquet     one row per sequence, SAMPLES_SCHEMA
    manifest.parquet    one row per file except itself and dataset.json, MANIFEST_SCHEMA
    README.md           the dataset card
    report.html         the run's report, when the run has one

The format string is ``lfhcp-dataset/<major>``. Readers accept exactly major 1; a lower major is
"too old" (re-publish it with this package), a higher one "too new" (upgrade lfhcp-data).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pyarrow as pa

from lfhcp_data.errors import InputError
from lfhcp_data.layout import (
    DATASET_JSON,
    DATASET_ZARR,
    MANIFEST_FILE,
    README_FILE,
    REPORT_FILE,
    SAMPLES_FILE,
)

FORMAT_NAME = "lfhcp-dataset"
FORMAT_MAJOR = 1
FORMAT_VERSION = f"{FORMAT_NAME}/{FORMAT_MAJOR}"

#: Files whose manifest rows make the content fingerprint (the data, not the card or the report).
DATA_PATHS = (f"{DATASET_ZARR}/", SAMPLES_FILE)
#: Everything a publish may leave in a version folder (used to clear an interrupted publish).
DATASET_ENTRIES = frozenset(
    {DATASET_JSON, DATASET_ZARR, SAMPLES_FILE, MANIFEST_FILE, README_FILE, REPORT_FILE}
)

# Geometry of a sequence (docs/method.md section 7).
STEPS = 47  # scans per sequence: plan steps 0, 5, ..., 230 at 10 Hz
BEAMS = 720  # beams from -135 to +135 degrees, both ends included
MAX_RANGE_MM = 5000  # 5 m; also the value of a beam with no return
MM_PER_M = 1000.0
WINDOW_SPAN_STEPS = 249  # odometry steps a window covers: windows overlap when bases differ by less
DEFAULT_K_SLOTS = 27  # 7 critical + 20 random obstacle slots
DEFAULT_ROWS_PER_CHUNK = 32  # sequences per chunk: a scans chunk is 32 * 47 * 720 * 2 B = 2.2 MB
DEFAULT_ROWS_PER_SHARD = 2048  # sequences per shard: a scans shard is about 140 MB uncompressed

# obstacle_kind values.
EMPTY, CRITICAL, RANDOM = 0, 1, 2
OBSTACLE_KINDS = {EMPTY: "empty", CRITICAL: "critical", RANDOM: "random"}
# samples.parquet ``kind`` values.
SEQUENCE_KINDS = ("critical", "open_space")

SEMVER = re.compile(r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)(?:-[0-9A-Za-z.-]+)?$")


@dataclass(frozen=True)
class ArraySpec:
    """One array of ``dataset.zarr``: its shape after the sequence axis ("K" = obstacle slots)."""

    name: str
    dtype: str
    trailing: tuple[int | str, ...]
    fill_value: float | int
    unit: str
    description: str

    def shape(self, n_sequences: int, k_slots: int) -> tuple[int, ...]:
        """The full shape ``(n_sequences, *trailing)`` with K replaced by ``k_slots``."""
        return (n_sequences, *(k_slots if d == "K" else int(d) for d in self.trailing))


NAN = float("nan")
ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("scans", "uint16", (STEPS, BEAMS), MAX_RANGE_MM, "mm", "range per beam; 5000 = no return"),
    ArraySpec(
        "pose",
        "float32",
        (STEPS, 3),
        NAN,
        "m, m, rad",
        "robot x, y, yaw in the window frame (plan start = origin)",
    ),
    ArraySpec("cmd", "float32", (STEPS, 2), NAN, "m/s, rad/s", "commanded v, omega"),
    ArraySpec(
        "goal", "float32", (STEPS, 2), NAN, "", "unit vector to the plan's end, robot frame at that step"
    ),
    ArraySpec(
        "obstacles",
        "float32",
        ("K", STEPS, 2),
        NAN,
        "m",
        "obstacle centres, window frame; NaN in empty slots",
    ),
    ArraySpec(
        "obstacle_velocity",
        "float32",
        ("K", STEPS, 2),
        NAN,
        "m/s",
        "obstacle velocities, window frame; NaN in empty slots",
    ),
    ArraySpec("obstacle_kind", "int8", ("K",), EMPTY, "", "0 empty, 1 critical, 2 random"),
    ArraySpec("obstacle_radius", "float32", ("K",), NAN, "m", "obstacle radius; NaN in empty slots"),
)
ARRAY_SPECS = {spec.name: spec for spec in ARRAYS}


def _field(name: str, type_: pa.DataType, description: str, unit: str = "") -> pa.Field:
    return pa.field(name, type_, nullable=False, metadata={"description": description, "unit": unit})


#: ``samples.parquet``: one row per sequence, in array order.
SAMPLES_SCHEMA = pa.schema(
    [
        _field("sequence_id", pa.int64(), "row of the sequence in every dataset.zarr array"),
        _field("window_id", pa.int64(), "window (plan) the sequence was rendered from (window stage index)"),
        _field("sample_id", pa.int32(), "obstacle-trajectory sample of that window, 0 .. S2-1"),
        _field("kind", pa.string(), "critical (hallucinated critical points) or open_space (no obstacles)"),
        _field("n_critical", pa.int32(), "critical obstacles in the sequence (slots of kind 1)"),
        _field("n_random", pa.int32(), "random augmentation obstacles (slots of kind 2)"),
        _field("seed", pa.uint64(), "seed the sample's randomness was derived from"),
        _field("recording", pa.int32(), "source recording (order of ingest's sources)"),
        _field(
            "base_step", pa.int64(), "odometry row of the window's base pose within its recording", "step"
        ),
    ]
)

#: ``manifest.parquet``: one row per file, sorted by path.
MANIFEST_SCHEMA = pa.schema(
    [
        _field("path", pa.string(), "path relative to the manifest's folder, POSIX separators"),
        _field("bytes", pa.int64(), "size of the file", "B"),
        _field("sha256", pa.string(), "hex sha256 of the file's bytes"),
    ]
)


class FormatTooOldError(InputError):
    """The dataset was written by an older major format version than this package reads."""


class FormatTooNewError(InputError):
    """The dataset was written by a newer major format version than this package reads."""


def check_format(value: object, file: str) -> int:
    """The major version of a format string, or an error saying which side of FORMAT_MAJOR it is."""
    match = re.fullmatch(rf"{FORMAT_NAME}/(\d+)(?:\.\d+)*", value) if isinstance(value, str) else None
    if match is None:
        raise InputError(
            file,
            "format",
            f"{value!r} is not an lfhcp dataset format",
            f"point at a folder published by lfhcp-data ({FORMAT_VERSION})",
        )
    major = int(match.group(1))
    if major < FORMAT_MAJOR:
        raise FormatTooOldError(
            file,
            "format",
            f"{value} is older than the {FORMAT_VERSION} this package reads",
            "re-publish the run with this lfhcp-data, or install the lfhcp-data release that wrote it",
        )
    if major > FORMAT_MAJOR:
        raise FormatTooNewError(
            file,
            "format",
            f"{value} is newer than the {FORMAT_VERSION} this package reads",
            "upgrade lfhcp-data (pip install -U lfhcp-data)",
        )
    return major


def is_data_path(path: str) -> bool:
    """Whether a manifest path belongs to the data (``dataset.zarr/**`` or ``samples.parquet``)."""
    return path == SAMPLES_FILE or path.startswith(DATA_PATHS[0])


@dataclass(frozen=True)
class Layout:
    """How a dataset's sequences are split into chunks and shards (from the group's attributes)."""

    n_sequences: int
    k_slots: int
    rows_per_chunk: int
    rows_per_shard: int

    @property
    def n_shards(self) -> int:
        """Number of shard files per array: ceil(n_sequences / rows_per_shard)."""
        return -(-self.n_sequences // self.rows_per_shard)

    def shard_rows(self, shard_index: int) -> tuple[int, int]:
        """The sequences ``[start, stop)`` of one shard (the last one may be short)."""
        if not 0 <= shard_index < self.n_shards:
            raise InputError(
                DATASET_ZARR,
                "shard_index",
                f"{shard_index} is outside 0 .. {self.n_shards - 1}",
                "write only the shards missing_shards lists",
            )
        start = shard_index * self.rows_per_shard
        return start, min(self.n_sequences, start + self.rows_per_shard)
