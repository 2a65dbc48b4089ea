"""Odometry as a table: Parquet or CSV with the documented columns, at any rate.

Columns (the names of :data:`~lfhcp_data.sources.odometry.ODOMETRY_COLUMNS`): ``t`` (s, any
origin, strictly increasing, uniform or not), ``x y z`` (m, world frame), ``qx qy qz qw``
(quaternion), ``vx vy vz`` (m/s, world frame), ``wx wy wz`` (rad/s, world frame), and the
optional pair ``cmd_v`` (m/s), ``cmd_w`` (rad/s). A table with neither command column reads
as commands 0, like a bag without a command topic; one with only one of them is refused, as
it is most likely a misspelt name. Other columns are ignored. Integer columns are accepted;
an empty cell (CSV) or a null (Parquet) is an error naming its row (0 = first data row).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.sources.formats import SourceFormat, has_suffix
from lfhcp_data.sources.odometry import FIELD_COLUMNS, ODOMETRY_COLUMNS, Odometry, numeric_column
from lfhcp_data.sources.validate import Label, RawOdometry, check_file, check_present, validate

COMMAND_COLUMNS: tuple[str, ...] = ("cmd_v", "cmd_w")
REQUIRED_COLUMNS: tuple[str, ...] = tuple(c for c in ODOMETRY_COLUMNS if c not in COMMAND_COLUMNS)
_FIX_COLUMNS = f"give columns {', '.join(REQUIRED_COLUMNS)} and optionally both of cmd_v, cmd_w"


def read_parquet(path: Path, config: IngestConfig) -> Odometry:
    """Read a Parquet odometry table: an Odometry on the ``config.rate_hz`` clock."""
    check_file(path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise InputError(
            str(path),
            "parquet",
            f"cannot be read as Parquet ({exc})",
            "the file is truncated or not Parquet; write it again",
        ) from None
    return _read_table(table, str(path), config)


def read_csv(path: Path, config: IngestConfig) -> Odometry:
    """Read a CSV odometry table (header line, comma-separated): an Odometry on the clock."""
    check_file(path)
    options = pa_csv.ConvertOptions(
        column_types={name: pa.float64() for name in ODOMETRY_COLUMNS},
        null_values=[""],
        strings_can_be_null=False,
    )
    try:
        table = pa_csv.read_csv(path, convert_options=options)
    except pa.ArrowInvalid as exc:
        raise _csv_problem(path, exc) from None
    return _read_table(table, str(path), config)


def _read_table(table: pa.Table, file: str, config: IngestConfig) -> Odometry:
    """Columns of an odometry table -> validated Odometry."""
    names = table.column_names
    check_present(names, REQUIRED_COLUMNS, file, "column", _FIX_COLUMNS)
    commands = [name for name in COMMAND_COLUMNS if name in names]
    if len(commands) == 1:
        (other,) = set(COMMAND_COLUMNS) - set(commands)
        raise InputError(file, other, f"missing column while {commands[0]} is present", _FIX_COLUMNS)
    values = {name: numeric_column(table, name, file) for name in REQUIRED_COLUMNS + tuple(commands)}
    t = values["t"]
    fields = {
        name: values[columns[0]] if len(columns) == 1 else np.column_stack([values[c] for c in columns])
        for name, columns in FIELD_COLUMNS.items()
        if name not in COMMAND_COLUMNS
    }
    empty = np.zeros(0, dtype=np.float64)
    raw = RawOdometry(
        t=fields["t"],
        pos=fields["pos"],
        ori=fields["ori"],
        vel=fields["vel"],
        ang_vel=fields["ang_vel"],
        cmd_t=t if commands else empty,
        cmd_v=values["cmd_v"] if commands else empty,
        cmd_w=values["cmd_w"] if commands else empty,
        labels={
            **{name: Label(", ".join(columns), columns) for name, columns in FIELD_COLUMNS.items()},
            "cmd_t": Label.single("t"),
        },
    )
    return validate(raw, file, config)


def _csv_problem(path: Path, exc: pa.ArrowInvalid) -> InputError:
    """Locate a CSV parse failure: the first ragged line or non-numeric cell of a known column."""
    file = str(path)
    with path.open(newline="", encoding="utf-8", errors="replace") as stream:
        lines = csv.reader(stream)
        header = next(lines, [])
        for row, cells in enumerate(lines):
            if len(cells) != len(header):
                return InputError(
                    file,
                    "csv",
                    f"line has {len(cells)} fields but the header has {len(header)} (a ragged or truncated line)",
                    "complete or drop the line; every line needs one value per header column",
                    row=row,
                )
            for name, cell in zip(header, cells):
                if name in ODOMETRY_COLUMNS and cell.strip() and not _is_number(cell):
                    return InputError(
                        file, name, f"{cell!r} is not a number", "write a decimal number", row=row
                    )
    return InputError(
        file, "csv", f"cannot be parsed ({exc})", "write a comma-separated file with a header line"
    )


def _is_number(text: str) -> bool:
    """Whether a CSV cell parses as a float."""
    try:
        float(text)
    except ValueError:
        return False
    return True


PARQUET = SourceFormat(read_parquet, has_suffix(".parquet"), "a Parquet table of the odometry columns")
CSV = SourceFormat(read_csv, has_suffix(".csv"), "a CSV table of the odometry columns")
