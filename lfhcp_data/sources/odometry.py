"""The one in-memory and on-disk form of an ingested recording: uniform odometry in the world frame.

Every reader ends in an :class:`Odometry`; the ingest stage stores it as one Parquet table with
:data:`ODOMETRY_SCHEMA` (16 float64 columns, units in the field metadata), and
:func:`from_table` gives back exactly the arrays :func:`to_table` was given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from lfhcp_data.errors import InputError

SCHEMA_NAME = "lfhcp.odometry"
SCHEMA_VERSION = "1"

# (column, unit, meaning), in table order.
_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("t", "s", "time of the step; uniform at the ingest rate"),
    ("x", "m", "position x, world frame"),
    ("y", "m", "position y, world frame"),
    ("z", "m", "position z, world frame"),
    ("qx", "1", "orientation quaternion x (unit quaternion, order x y z w)"),
    ("qy", "1", "orientation quaternion y"),
    ("qz", "1", "orientation quaternion z"),
    ("qw", "1", "orientation quaternion w"),
    ("vx", "m/s", "linear velocity x, world frame"),
    ("vy", "m/s", "linear velocity y, world frame"),
    ("vz", "m/s", "linear velocity z, world frame"),
    ("wx", "rad/s", "angular velocity x, world frame"),
    ("wy", "rad/s", "angular velocity y, world frame"),
    ("wz", "rad/s", "angular velocity z, world frame"),
    ("cmd_v", "m/s", "commanded linear velocity (0 where no command)"),
    ("cmd_w", "rad/s", "commanded angular velocity (0 where no command)"),
)

ODOMETRY_COLUMNS: tuple[str, ...] = tuple(name for name, _, _ in _COLUMNS)

ODOMETRY_SCHEMA: pa.Schema = pa.schema(
    [
        pa.field(name, pa.float64(), nullable=False, metadata={"unit": unit, "description": meaning})
        for name, unit, meaning in _COLUMNS
    ],
    metadata={"schema": SCHEMA_NAME, "version": SCHEMA_VERSION},
)

# Odometry attribute -> its table columns.
FIELD_COLUMNS: dict[str, tuple[str, ...]] = {
    "t": ("t",),
    "pos": ("x", "y", "z"),
    "ori": ("qx", "qy", "qz", "qw"),
    "vel": ("vx", "vy", "vz"),
    "ang_vel": ("wx", "wy", "wz"),
    "cmd_v": ("cmd_v",),
    "cmd_w": ("cmd_w",),
}


@dataclass(frozen=True, eq=False)
class Odometry:
    """A uniform odometry recording in the world frame. All arrays float64 with T rows.

    Attributes:
        t: (T,) s, strictly increasing, uniform at the ingest rate (bags keep their absolute
            stamps, pickles and the synthetic robot start at 0).
        pos: (T, 3) m, world-frame position.
        ori: (T, 4) unit quaternion, order x y z w, body to world.
        vel: (T, 3) m/s, world-frame linear velocity.
        ang_vel: (T, 3) rad/s, world-frame angular velocity.
        cmd_v: (T,) m/s, commanded linear velocity (0 where there was no command).
        cmd_w: (T,) rad/s, commanded angular velocity (0 where there was no command).
    """

    t: np.ndarray
    pos: np.ndarray
    ori: np.ndarray
    vel: np.ndarray
    ang_vel: np.ndarray
    cmd_v: np.ndarray
    cmd_w: np.ndarray

    def __post_init__(self) -> None:
        """Hold the class invariant: float64 arrays of the documented shapes and a common length.

        Readers build this only from validated arrays, so a failure here is a bug, not bad data.
        """
        steps = len(self.t)
        for name, columns in FIELD_COLUMNS.items():
            value = getattr(self, name)
            shape = (steps,) if len(columns) == 1 else (steps, len(columns))
            if not isinstance(value, np.ndarray) or value.dtype != np.float64 or value.shape != shape:
                raise ValueError(f"Odometry.{name} must be a float64 array of shape {shape}")


def to_table(odom: Odometry) -> pa.Table:
    """The recording as a Parquet-ready table with :data:`ODOMETRY_SCHEMA` (T rows, 16 columns)."""
    arrays = []
    for name, columns in FIELD_COLUMNS.items():
        value = getattr(odom, name)
        for index in range(len(columns)):
            arrays.append(pa.array(value if value.ndim == 1 else value[:, index], type=pa.float64()))
    return pa.Table.from_arrays(arrays, schema=ODOMETRY_SCHEMA)


def from_table(table: pa.Table, file: str) -> Odometry:
    """Read back a table written by :func:`to_table`: the inverse of it, bit for bit.

    ``file`` names the table's origin in errors. Raises InputError when a column is missing,
    not numeric, or holds nulls.
    """
    missing = [name for name in ODOMETRY_COLUMNS if name not in table.column_names]
    if missing:
        raise InputError(
            file,
            ", ".join(missing),
            f"missing column{'s' if len(missing) > 1 else ''}",
            f"write all of {', '.join(ODOMETRY_COLUMNS)} (see the odometry schema)",
        )
    values = {name: numeric_column(table, name, file) for name in ODOMETRY_COLUMNS}
    fields = {
        name: values[columns[0]] if len(columns) == 1 else np.column_stack([values[c] for c in columns])
        for name, columns in FIELD_COLUMNS.items()
    }
    return Odometry(**fields)


def numeric_column(table: pa.Table, name: str, file: str) -> np.ndarray:
    """Column ``name`` of a table as float64 (T,), integers accepted.

    Raises InputError naming ``file`` and the column when it is not numeric, or naming the first
    row (0 = first data row) that holds a null (a Parquet null or an empty CSV cell).
    """
    column = table.column(name)
    if not (pa.types.is_floating(column.type) or pa.types.is_integer(column.type)):
        problem = f"column has type {column.type}, not a number"
        raise InputError(file, name, problem, "store numbers (seconds, metres, ...) as float64")
    if column.null_count:
        row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        raise InputError(file, name, "value is missing (empty cell or null)", "fill or drop the row", row=row)
    return column.to_numpy().astype(np.float64)
