"""The checks every reader's arrays pass before they become an :class:`Odometry`.

A reader only decodes its format into a :class:`RawOdometry` (arrays as found, with the names
the user knows them by); :func:`validate` then checks shapes, lengths, finiteness, quaternion
norms, timestamp order and gaps, rotates body-frame twist into the world frame, resamples onto
the uniform clock (:mod:`lfhcp_data.sources.resample`) and checks the result is long enough
for one window. Every failure is an :class:`~lfhcp_data.errors.InputError` naming the file, the
field as the user wrote it, and the row: 0-based, counting data rows (array index, table row
after the header, message number on the topic).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfhcp_data.config.ingest import IngestConfig, PhysicalLimits
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.frames import body_to_world
from lfhcp_data.sources import resample
from lfhcp_data.sources.odometry import Odometry

# field -> number of columns (0: a 1-D array); odometry fields share the stamps t, command
# fields share cmd_t.
ODOMETRY_FIELDS: dict[str, int] = {"t": 0, "pos": 3, "ori": 4, "vel": 3, "ang_vel": 3}
COMMAND_FIELDS: dict[str, int] = {"cmd_t": 0, "cmd_v": 0, "cmd_w": 0}
UNIT_NORM_EPS = 1e-12  # a quaternion this close to unit norm is already normalised (float64 rounding)


@dataclass(frozen=True)
class Label:
    """How the user's file names one field: as a whole, and column by column.

    For example ``Label("pos", ("pos[:, 0]", "pos[:, 1]", "pos[:, 2]"))`` for a pickle and
    ``Label("x, y, z", ("x", "y", "z"))`` for a table.
    """

    whole: str
    columns: tuple[str, ...]

    @classmethod
    def single(cls, name: str) -> Label:
        """The label of a one-column field."""
        return cls(name, (name,))


@dataclass(frozen=True, eq=False)
class RawOdometry:
    """A recording as a reader decoded it, not yet checked: any rate, any dtype, any shape.

    Attributes:
        t: (T,) s, odometry stamps (absolute or relative).
        pos: (T, 3) m, world frame.
        ori: (T, 4) quaternion x y z w, not necessarily unit.
        vel: (T, 3) m/s, world frame, or body frame when ``body_frame_twist``.
        ang_vel: (T, 3) rad/s, world frame, or body frame when ``body_frame_twist``.
        cmd_t: (C,) s, command stamps on the same clock as t (C may be 0: no commands).
        cmd_v: (C,) m/s, commanded linear velocity.
        cmd_w: (C,) rad/s, commanded angular velocity.
        labels: field name above -> how the file names it, for every field.
        body_frame_twist: vel and ang_vel are in the body (child) frame, as in nav_msgs/Odometry.
    """

    t: np.ndarray
    pos: np.ndarray
    ori: np.ndarray
    vel: np.ndarray
    ang_vel: np.ndarray
    cmd_t: np.ndarray
    cmd_v: np.ndarray
    cmd_w: np.ndarray
    labels: Mapping[str, Label]
    body_frame_twist: bool = False


def check_present(present: Iterable[str], required: Iterable[str], file: str, kind: str, fix: str) -> None:
    """Refuse a file lacking any of the required keys or columns, naming all that are missing."""
    have = set(present)
    missing = [name for name in required if name not in have]
    if missing:
        plural = "s" if len(missing) > 1 else ""
        raise InputError(file, ", ".join(missing), f"missing {kind}{plural}", fix)


def check_file(path: Path) -> None:
    """Refuse a path that is not a readable, non-empty file."""
    if not path.is_file():
        raise InputError(str(path), "file", "does not exist or is not a file", "give the path of a recording")
    if path.stat().st_size == 0:
        raise InputError(str(path), "file", "file is empty (0 bytes)", "re-export the recording")


def validate(raw: RawOdometry, file: str, config: IngestConfig) -> Odometry:
    """Check a decoded recording and put it on the uniform clock of ``config.rate_hz``.

    Returns the :class:`Odometry` (float64, unit quaternions, world-frame twist, N >= min_steps
    rows). Raises InputError at the first problem found, in this order: shapes and dtypes,
    emptiness, lengths, NaN or inf (earliest row), physical limits (``config.limits``), timestamp
    order, gaps, quaternion norms, command stamp order, length after resampling.
    """
    fields = {**ODOMETRY_FIELDS, **COMMAND_FIELDS}
    arrays = {name: _as_float_array(raw, name, columns, file) for name, columns in fields.items()}
    steps = len(arrays["t"])
    if steps == 0:
        raise InputError(
            file, raw.labels["t"].whole, "recording is empty (0 rows)", "give a recording with data"
        )
    _check_lengths(raw, arrays, ODOMETRY_FIELDS, file)
    _check_lengths(raw, arrays, COMMAND_FIELDS, file)
    _check_finite(raw, arrays, file)
    _check_limits(raw, arrays, file, config.limits)
    _check_increasing(raw.labels["t"].whole, arrays["t"], file, strict=True)
    _check_gaps(raw.labels["t"].whole, arrays["t"], file, config.max_gap_s)
    ori = _unit_quaternions(raw.labels["ori"].whole, arrays["ori"], file, config.quat_tolerance)
    _check_increasing(raw.labels["cmd_t"].whole, arrays["cmd_t"], file, strict=False)
    vel, ang_vel = arrays["vel"], arrays["ang_vel"]
    if raw.body_frame_twist:
        vel, ang_vel = body_to_world(vel, ori), body_to_world(ang_vel, ori)
    odom = _resample(arrays, ori, vel, ang_vel, config)
    if len(odom.t) < config.min_steps:
        raise InputError(
            file,
            raw.labels["t"].whole,
            f"recording is {len(odom.t)} steps ({len(odom.t) / config.rate_hz:g} s at {config.rate_hz:g} Hz), "
            f"shorter than one window of {config.min_steps} steps",
            f"give a recording of at least {config.min_steps / config.rate_hz:g} s, or lower ingest.min_steps",
        )
    return odom


def _as_float_array(raw: RawOdometry, name: str, columns: int, file: str) -> np.ndarray:
    """Field ``name`` as a float64 array of the right rank and width, or an InputError."""
    label = raw.labels[name].whole
    value = getattr(raw, name)
    expected = "(T,)" if columns == 0 else f"(T, {columns})"
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "fiu":
        what = value.dtype if isinstance(value, np.ndarray) else type(value).__name__
        raise InputError(
            file, label, f"is {what}, not a numeric array", f"store a float array of shape {expected}"
        )
    shape_ok = value.ndim == 1 if columns == 0 else (value.ndim == 2 and value.shape[1] == columns)
    if not shape_ok:
        problem = f"has shape {value.shape}, expected {expected}"
        raise InputError(file, label, problem, f"store an array of shape {expected}")
    return value.astype(np.float64, copy=False)


def _check_lengths(
    raw: RawOdometry, arrays: dict[str, np.ndarray], fields: Mapping[str, int], file: str
) -> None:
    """All fields of one group (odometry or commands) must have the same number of rows."""
    names = list(fields)
    lengths = {name: len(arrays[name]) for name in names}
    first = names[0]
    for name in names[1:]:
        if lengths[name] != lengths[first]:
            raise InputError(
                file,
                raw.labels[name].whole,
                f"has {lengths[name]} rows but {raw.labels[first].whole} has {lengths[first]}",
                "give every field the same number of rows",
            )


def _check_finite(raw: RawOdometry, arrays: dict[str, np.ndarray], file: str) -> None:
    """Refuse NaN or inf anywhere, naming the earliest bad row and its column."""
    worst: tuple[int, str, float] | None = None
    for name, value in arrays.items():
        table = value if value.ndim == 2 else value[:, None]
        bad_rows = np.flatnonzero(~np.isfinite(table).all(axis=1))
        if bad_rows.size and (worst is None or bad_rows[0] < worst[0]):
            row = int(bad_rows[0])
            column = int(np.flatnonzero(~np.isfinite(table[row]))[0])
            worst = (row, raw.labels[name].columns[column], float(table[row, column]))
    if worst is not None:
        row, label, number = worst
        raise InputError(
            file, label, f"value is {number}", "drop or repair the row (values must be finite)", row=row
        )


def _check_limits(raw: RawOdometry, arrays: dict[str, np.ndarray], file: str, limits: PhysicalLimits) -> None:
    """Refuse values no robot of the class can have, naming the earliest bad row of each field in turn
    and the column that breaks the bound (for a vector bound: its largest component)."""
    bounds = (
        ("pos", limits.max_position, False, "ingest.limits.max_position", "m"),
        ("vel", limits.max_speed, True, "ingest.limits.max_speed", "m/s"),
        ("ang_vel", limits.max_angular_rate, True, "ingest.limits.max_angular_rate", "rad/s"),
        ("cmd_v", limits.max_command_speed, False, "ingest.limits.max_command_speed", "m/s"),
        ("cmd_w", limits.max_command_angular_rate, False, "ingest.limits.max_command_angular_rate", "rad/s"),
    )
    for name, bound, as_norm, key, unit in bounds:
        value = arrays[name] if arrays[name].ndim == 2 else arrays[name][:, None]
        with np.errstate(over="ignore"):
            size = np.linalg.norm(value, axis=1) if as_norm else np.abs(value).max(axis=1)
        bad = np.flatnonzero(size > bound)
        if bad.size:
            row = int(bad[0])
            column = int(np.argmax(np.abs(value[row])))
            what = (
                f"{'speed' if name == 'vel' else 'rate'} {size[row]:.6g} {unit}"
                if as_norm
                else f"value {value[row, column]:.6g} {unit}"
            )
            raise InputError(
                file,
                raw.labels[name].columns[column],
                f"{what} is beyond {key} = {bound:g}",
                f"repair the row, or raise {key} for a robot that really goes there",
                row=row,
            )


def _check_increasing(label: str, t: np.ndarray, file: str, strict: bool) -> None:
    """Stamps must increase (strictly, or at least not decrease); name the first row that doesn't."""
    if len(t) < 2:
        return
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0 if strict else step < 0)
    if bad.size == 0:
        return
    row = int(bad[0]) + 1
    if step[row - 1] == 0:
        problem = f"timestamp {t[row]:.9g} s duplicates row {row - 1}"
    else:
        problem = f"timestamp {t[row]:.9g} s goes back {-step[row - 1]:.6g} s from row {row - 1}"
    raise InputError(file, label, problem, "sort the rows by time and drop duplicated stamps", row=row)


def _check_gaps(label: str, t: np.ndarray, file: str, max_gap_s: float) -> None:
    """No two consecutive stamps may be more than max_gap_s apart (interpolation would invent data)."""
    step = np.diff(t)
    bad = np.flatnonzero(step > max_gap_s)
    if bad.size:
        row = int(bad[0]) + 1
        raise InputError(
            file,
            label,
            f"gap of {step[row - 1]:.6g} s after row {row - 1} exceeds ingest.max_gap_s = {max_gap_s:g} s",
            "split the recording at the gap, or raise ingest.max_gap_s",
            row=row,
        )


def _unit_quaternions(label: str, ori: np.ndarray, file: str, tolerance: float) -> np.ndarray:
    """Quaternions (T, 4) renormalised when their norm is within tolerance of 1; else an InputError."""
    with np.errstate(over="ignore"):  # a huge component gives norm inf, refused below
        norms = np.linalg.norm(ori, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > tolerance)
    if bad.size:
        row = int(bad[0])
        raise InputError(
            file,
            label,
            f"quaternion norm is {norms[row]:.6g}, not within {tolerance:g} of 1",
            "store unit quaternions in x, y, z, w order, or raise ingest.quat_tolerance",
            row=row,
        )
    # Unit to rounding already (as in an ingested table): left bit for bit, so re-ingesting is exact.
    return np.where(np.abs(norms - 1.0)[:, None] > UNIT_NORM_EPS, ori / norms[:, None], ori)


def _resample(
    arrays: dict[str, np.ndarray], ori: np.ndarray, vel: np.ndarray, ang_vel: np.ndarray, config: IngestConfig
) -> Odometry:
    """The checked arrays on the uniform clock (see :mod:`lfhcp_data.sources.resample`)."""
    t, pos = arrays["t"], arrays["pos"]
    clock = resample.uniform_clock(t, config.rate_hz)
    if not resample.is_on_clock(t, clock):
        pos = resample.interpolate_linear(t, pos, clock)
        ori = resample.slerp(t, ori, clock)
        vel = resample.interpolate_linear(t, vel, clock)
        ang_vel = resample.interpolate_linear(t, ang_vel, clock)
    cmd_t, t0, timeout = arrays["cmd_t"], float(t[0]), config.cmd_timeout_s
    return Odometry(
        t=t0 + clock,
        pos=pos,
        ori=ori,
        vel=vel,
        ang_vel=ang_vel,
        cmd_v=resample.hold(cmd_t, arrays["cmd_v"], t0, clock, timeout),
        cmd_w=resample.hold(cmd_t, arrays["cmd_w"], t0, clock, timeout),
    )
