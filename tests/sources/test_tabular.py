"""Parquet and CSV tables: exact round trips, optional commands, and resampling of other rates."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest

from lfhcp_data.kernels.frames import yaw_from_quat
from lfhcp_data.sources import read_source, to_table
from tests.factories import assert_same_odometry, trajectory


def _write(table: pa.Table, path):
    """Write table as Parquet or CSV, by path's suffix."""
    (pq.write_table if path.suffix == ".parquet" else pa_csv.write_csv)(table, path)
    return path


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_table_of_the_ingested_recording_reads_back_exactly(tmp_path, pickled, config, suffix):
    path = _write(to_table(pickled), tmp_path / f"odometry{suffix}")
    assert_same_odometry(read_source(path, config), pickled, atol=0)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_table_without_commands_reads_as_commands_zero(tmp_path, pickled, config, suffix):
    path = _write(to_table(pickled).drop_columns(["cmd_v", "cmd_w"]), tmp_path / f"odometry{suffix}")
    odom = read_source(path, config)
    assert not odom.cmd_v.any() and not odom.cmd_w.any()
    np.testing.assert_array_equal(odom.pos, pickled.pos)


def test_integer_columns_extra_columns_and_any_time_origin_are_accepted(tmp_path, pickled, config):
    table = to_table(pickled)
    steps = table.num_rows
    table = table.set_column(0, "t", pa.array(np.arange(steps) / 50.0 + 1234.5))
    table = table.set_column(3, "z", pa.array(np.zeros(steps, dtype=np.int64)))
    table = table.append_column("battery", pa.array(["full"] * steps))
    odom = read_source(_write(table, tmp_path / "extra.parquet"), config)
    assert odom.t[0] == 1234.5
    np.testing.assert_array_equal(odom.pos[:, 2], 0.0)
    np.testing.assert_allclose(odom.t - 1234.5, np.arange(steps) / 50.0, atol=1e-9)


def test_a_25hz_table_is_resampled_to_50hz(tmp_path, config):
    t = np.arange(200) / 25.0
    truth = trajectory(t)
    columns = {
        "t": t,
        **dict(zip(("x", "y", "z"), truth["pos"].T)),
        **dict(zip(("qx", "qy", "qz", "qw"), truth["ori"].T)),
        **dict(zip(("vx", "vy", "vz"), truth["vel"].T)),
        **dict(zip(("wx", "wy", "wz"), truth["ang_vel"].T)),
        "cmd_v": truth["cmd_vel"],
        "cmd_w": truth["cmd_ang_vel"],
    }
    odom = read_source(_write(pa.table(columns), tmp_path / "slow.csv"), config)

    assert len(odom.t) == 2 * 200 - 1
    np.testing.assert_allclose(odom.t, np.arange(399) / 50.0, atol=1e-12)
    # Rows on a source stamp keep its values; rows between are linear midpoints (position and
    # velocity), slerp midpoints (orientation) and the earlier command (zero-order hold).
    np.testing.assert_allclose(odom.pos[::2], truth["pos"], atol=1e-12)
    np.testing.assert_allclose(odom.pos[1::2], (truth["pos"][:-1] + truth["pos"][1:]) / 2, atol=1e-12)
    np.testing.assert_allclose(odom.vel[1::2], (truth["vel"][:-1] + truth["vel"][1:]) / 2, atol=1e-12)
    yaw = np.unwrap(yaw_from_quat(odom.ori))
    np.testing.assert_allclose(yaw, np.unwrap(yaw_from_quat(trajectory(odom.t)["ori"])), atol=1e-4)
    np.testing.assert_array_equal(odom.cmd_v[1::2], truth["cmd_vel"][:-1])
    np.testing.assert_array_equal(odom.cmd_v[::2], truth["cmd_vel"])
