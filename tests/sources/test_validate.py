"""Every kind of bad input is refused with an InputError naming the file, the field and the row."""

from __future__ import annotations

import pickle

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.sources import Odometry, read_source, to_table
from tests.factories import bag_stamps, recording, write_pickle, write_ros1_bag


def _set(key, row, column, value):
    """A mutation of a recording dict: data[key][row, column] = value."""

    def mutate(data):
        data[key][(row, column) if data[key].ndim == 2 else row] = value

    return mutate


def _drop(*keys):
    """A mutation deleting keys."""

    def mutate(data):
        for key in keys:
            del data[key]

    return mutate


def _replace(key, make):
    """A mutation replacing data[key] by make(data[key])."""

    def mutate(data):
        data[key] = make(data[key])

    return mutate


PICKLE_CASES = {
    "missing key": (_drop("vel"), "vel", None, "missing key"),
    "missing keys": (_drop("vel", "cmd_ang_vel"), "vel, cmd_ang_vel", None, "missing keys"),
    "length mismatch": (_replace("ori", lambda a: a[:-3]), "ori", None, "has 397 rows but pos has 400"),
    "command length mismatch": (
        _replace("cmd_vel", lambda a: a[:10]),
        "cmd_vel",
        None,
        "has 10 rows but pos has 400",
    ),
    "wrong width": (_replace("pos", lambda a: a[:, :2]), "pos", None, "has shape (400, 2), expected (T, 3)"),
    "not numeric": (_replace("cmd_vel", lambda a: a.astype(str)), "cmd_vel", None, "not a numeric array"),
    "not an array": (_replace("vel", lambda a: a.tolist()), "vel", None, "list, not a numeric array"),
    "nan": (_set("pos", 17, 1, np.nan), "pos[:, 1]", 17, "value is nan"),
    "inf": (_set("cmd_vel", 300, None, np.inf), "cmd_vel", 300, "value is inf"),
    "quaternion off unit norm": (
        _set("ori", 42, slice(None), np.float32(0.75)),
        "ori",
        42,
        "quaternion norm is 1.5",
    ),
    "zero quaternion": (_set("ori", 99, slice(None), 0.0), "ori", 99, "quaternion norm is 0"),
    "empty": (lambda d: d.update({k: v[:0] for k, v in d.items()}), "pos", None, "recording is empty"),
}


@pytest.mark.parametrize("case", PICKLE_CASES, ids=list(PICKLE_CASES))
def test_bad_pickle_contents_name_field_and_row(tmp_path, case, config):
    mutate, field, row, problem = PICKLE_CASES[case]
    data = recording(400)
    mutate(data)
    path = write_pickle(tmp_path / "bad.p", data)
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    error = caught.value
    assert (error.file, error.field, error.row) == (str(path), field, row), str(error)
    assert problem in error.problem
    assert str(error).startswith(f"{path}: {field}") and "Fix: " in str(error)


def test_the_earliest_bad_row_is_named_whichever_field_holds_it(tmp_path, config):
    data = recording(400)
    data["pos"][90, 0] = np.nan
    data["vel"][50, 2] = -np.inf
    with pytest.raises(InputError) as caught:
        read_source(write_pickle(tmp_path / "bad.p", data), config)
    assert (caught.value.field, caught.value.row) == ("vel[:, 2]", 50)


def test_a_recording_shorter_than_one_window_is_refused(tmp_path, config):
    path = write_pickle(tmp_path / "short.p", recording(248))
    with pytest.raises(InputError, match="248 steps .* shorter than one window of 249 steps"):
        read_source(path, config)
    assert len(read_source(write_pickle(tmp_path / "one.p", recording(249)), config).t) == 249


def test_quaternions_within_tolerance_are_renormalised(tmp_path, config):
    data = recording(400)
    data["ori"][10] *= np.float32(1.009)
    odom = read_source(write_pickle(tmp_path / "near.p", data), config)
    np.testing.assert_allclose(np.linalg.norm(odom.ori, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(odom.ori[10], recording(400)["ori"][10], atol=1e-6)
    strict = config.model_copy(update={"quat_tolerance": 0.001})
    with pytest.raises(InputError, match="quaternion norm is 1.009"):
        read_source(write_pickle(tmp_path / "near2.p", data), strict)


def _table_file(tmp_path, suffix, t):
    """The factory recording with stamps t (T,) s, written as Parquet or CSV."""
    data = {k: v.astype(np.float64) for k, v in recording(len(t)).items()}
    odom = Odometry(
        t=t,
        pos=data["pos"],
        ori=data["ori"],
        vel=data["vel"],
        ang_vel=data["ang_vel"],
        cmd_v=data["cmd_vel"],
        cmd_w=data["cmd_ang_vel"],
    )
    path = tmp_path / f"stamps{suffix}"
    (pq.write_table if suffix == ".parquet" else pa_csv.write_csv)(to_table(odom), path)
    return path


def _stamps_with(change):
    """400 stamps at 50 Hz, changed in place by change(t)."""
    t = np.arange(400) / 50.0
    change(t)
    return t


STAMP_CASES = {
    "goes back": (lambda t: t.__setitem__(10, t[8]), 10, "goes back 0.02 s from row 9"),
    "duplicated": (lambda t: t.__setitem__(10, t[9]), 10, "duplicates row 9"),
    "gap": (
        lambda t: t.__setitem__(slice(100, None), t[100:] + 0.7),
        100,
        "gap of 0.72 s after row 99 exceeds ingest.max_gap_s = 0.5 s",
    ),
}


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
@pytest.mark.parametrize("case", STAMP_CASES, ids=list(STAMP_CASES))
def test_bad_timestamps_name_the_row(tmp_path, case, suffix, config):
    change, row, problem = STAMP_CASES[case]
    path = _table_file(tmp_path, suffix, _stamps_with(change))
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert (caught.value.file, caught.value.field, caught.value.row) == (str(path), "t", row)
    assert problem in caught.value.problem


def test_a_gap_within_the_bound_is_interpolated(tmp_path, config):
    path = _table_file(
        tmp_path, ".parquet", _stamps_with(lambda t: t.__setitem__(slice(100, None), t[100:] + 0.3))
    )
    odom = read_source(path, config)
    assert len(odom.t) == 400 + 15
    np.testing.assert_allclose(np.diff(odom.t), 0.02, atol=1e-12)


def test_bad_stamps_in_a_bag_name_the_topic_and_message(tmp_path, rec, config):
    stamps = bag_stamps(400)
    stamps[250:] += 2_000_000_000  # a 2 s hole
    path = write_ros1_bag(tmp_path / "gap.bag", rec, stamps_ns=stamps)
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert (caught.value.field, caught.value.row) == ("/odom header.stamp", 250)
    stamps[250:] = stamps[249]  # a stuck clock
    path = write_ros1_bag(tmp_path / "dup.bag", rec, stamps_ns=stamps)
    with pytest.raises(InputError, match="duplicates row 249") as caught:
        read_source(path, config)
    assert caught.value.row == 250


def _truncated(path, keep):
    """Keep the first fraction ``keep`` of the file's bytes."""
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    return path


def _parquet(tmp_path, pickled):
    """The recording as a valid Parquet file."""
    path = tmp_path / "r.parquet"
    pq.write_table(to_table(pickled), path)
    return path


def _csv(tmp_path, pickled):
    """The recording as a valid CSV file (pyarrow's writer: quoted header, one line per row)."""
    path = tmp_path / "r.csv"
    pa_csv.write_csv(to_table(pickled), path)
    return path


def _pickle_file(tmp, _odom):
    """A valid 300-step pickle."""
    return write_pickle(tmp / "r.p", recording(300))


def _bag_file(tmp, _odom):
    """A valid 300-step ROS 1 bag."""
    return write_ros1_bag(tmp / "r.bag", recording(300))


def _text_file(tmp, _odom):
    """Text where a pickle should be."""
    (tmp / "r.p").write_text("hello")
    return tmp / "r.p"


def _pickled_list(tmp, _odom):
    """A valid pickle of something other than a dict."""
    path = tmp / "r.p"
    path.write_bytes(pickle.dumps([1, 2]))
    return path


FILE_CASES = {
    "zero-byte pickle": (
        lambda tmp, odom: _truncated(_pickle_file(tmp, odom), 0),
        "file",
        "file is empty (0 bytes)",
    ),
    "truncated pickle": (
        lambda tmp, odom: _truncated(_pickle_file(tmp, odom), 0.6),
        "pickle",
        "cannot be read as",
    ),
    "not a pickle": (_text_file, "pickle", "cannot be read as a pickle"),
    "pickle of a list": (_pickled_list, "pickle", "holds a list, not a dict"),
    "zero-byte parquet": (
        lambda tmp, odom: _truncated(_parquet(tmp, odom), 0),
        "file",
        "file is empty (0 bytes)",
    ),
    "truncated parquet": (
        lambda tmp, odom: _truncated(_parquet(tmp, odom), 0.5),
        "parquet",
        "cannot be read as",
    ),
    "zero-byte csv": (lambda tmp, odom: _truncated(_csv(tmp, odom), 0), "file", "file is empty (0 bytes)"),
    "csv ragged last line": (
        lambda tmp, odom: _ragged(_csv(tmp, odom)),
        "csv",
        "line has 3 fields but the header has",
    ),
    "csv header only": (lambda tmp, odom: _header_only(_csv(tmp, odom)), "t", "recording is empty (0 rows)"),
    "zero-byte bag": (
        lambda tmp, odom: _truncated(_bag_file(tmp, odom), 0),
        "file",
        "file is empty (0 bytes)",
    ),
    "truncated bag": (lambda tmp, odom: _truncated(_bag_file(tmp, odom), 0.5), "bag", "cannot be read"),
}


def _ragged(path):
    """Cut the CSV in the middle of its last line (three fields left)."""
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1] + [",".join(lines[-1].split(",")[:3])]) + "\n")
    return path


def _header_only(path):
    """Keep only the header line."""
    path.write_text(path.read_text().splitlines()[0] + "\n")
    return path


@pytest.mark.parametrize("case", FILE_CASES, ids=list(FILE_CASES))
def test_empty_truncated_or_corrupt_files_are_refused(tmp_path, case, pickled, config):
    make, field, problem = FILE_CASES[case]
    path = make(tmp_path, pickled)
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert (caught.value.file, caught.value.field) == (str(path), field), str(caught.value)
    assert problem in caught.value.problem
    if case == "csv ragged last line":
        assert caught.value.row == len(pickled.t) - 1


@pytest.mark.parametrize(("cell", "problem"), [("fast", "'fast' is not a number"), ("", "value is missing")])
def test_a_bad_csv_cell_names_column_and_row(tmp_path, pickled, config, cell, problem):
    path = _csv(tmp_path, pickled)
    lines = path.read_text().splitlines()
    cells = lines[8].split(",")
    cells[9] = cell  # column vy of data row 7 (line 0 is the header)
    lines[8] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert (caught.value.field, caught.value.row) == ("vy", 7)
    assert problem in caught.value.problem


def test_missing_and_half_missing_columns(tmp_path, pickled, config):
    table = to_table(pickled)
    path = tmp_path / "cols.parquet"
    pq.write_table(table.drop_columns(["qw", "vz"]), path)
    with pytest.raises(InputError) as caught:
        read_source(path, config)
    assert caught.value.field == "qw, vz" and caught.value.problem == "missing columns"
    pq.write_table(table.drop_columns(["cmd_w"]), path)
    with pytest.raises(InputError, match="missing column while cmd_v is present") as caught:
        read_source(path, config)
    assert caught.value.field == "cmd_w"


def test_nulls_and_text_columns_in_parquet(tmp_path, pickled, config):
    table = to_table(pickled)
    path = tmp_path / "nulls.parquet"
    x = pa.array([None if i == 33 else v for i, v in enumerate(pickled.pos[:, 0])], pa.float64())
    pq.write_table(table.set_column(1, "x", x), path)
    with pytest.raises(InputError, match="value is missing") as caught:
        read_source(path, config)
    assert (caught.value.field, caught.value.row) == ("x", 33)
    pq.write_table(table.set_column(1, "x", pa.array([str(v) for v in pickled.pos[:, 0]])), path)
    with pytest.raises(InputError, match="not a number") as caught:
        read_source(path, config)
    assert caught.value.field == "x"
