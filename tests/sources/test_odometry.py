"""The odometry table: 16 typed columns with units, and an exact round trip through Parquet."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lfhcp_data.errors import InputError
from lfhcp_data.sources import ODOMETRY_COLUMNS, ODOMETRY_SCHEMA, Odometry, from_table, to_table


def test_the_schema_has_the_documented_columns_typed_with_units():
    assert ODOMETRY_COLUMNS == (
        "t",
        "x",
        "y",
        "z",
        "qx",
        "qy",
        "qz",
        "qw",
        "vx",
        "vy",
        "vz",
        "wx",
        "wy",
        "wz",
        "cmd_v",
        "cmd_w",
    )
    assert ODOMETRY_SCHEMA.names == list(ODOMETRY_COLUMNS)
    units = {field.name: field.metadata[b"unit"].decode() for field in ODOMETRY_SCHEMA}
    assert units == {
        "t": "s",
        "x": "m",
        "y": "m",
        "z": "m",
        "qx": "1",
        "qy": "1",
        "qz": "1",
        "qw": "1",
        "vx": "m/s",
        "vy": "m/s",
        "vz": "m/s",
        "wx": "rad/s",
        "wy": "rad/s",
        "wz": "rad/s",
        "cmd_v": "m/s",
        "cmd_w": "rad/s",
    }
    for field in ODOMETRY_SCHEMA:
        assert field.type == pa.float64() and not field.nullable and field.metadata[b"description"]


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=25, deadline=None)
@given(
    st.integers(1, 30).flatmap(
        lambda n: st.tuples(
            *(
                arrays(np.float64, shape, elements=finite)
                for shape in ((n,), (n, 3), (n, 4), (n, 3), (n, 3), (n,), (n,))
            )
        )
    )
)
def test_to_table_and_from_table_round_trip_bit_for_bit(columns):
    odom = Odometry(*columns)
    table = to_table(odom)
    assert table.schema.equals(ODOMETRY_SCHEMA, check_metadata=True)
    back = from_table(table, "memory")
    for name in ("t", "pos", "ori", "vel", "ang_vel", "cmd_v", "cmd_w"):
        assert np.array_equal(getattr(back, name), getattr(odom, name)), name


def test_the_round_trip_survives_a_parquet_file(tmp_path, pickled):
    path = tmp_path / "odometry.parquet"
    pq.write_table(to_table(pickled), path)
    table = pq.read_table(path)
    assert table.schema.field("vx").metadata[b"unit"] == b"m/s"
    back = from_table(table, str(path))
    for name in ("t", "pos", "ori", "vel", "ang_vel", "cmd_v", "cmd_w"):
        assert np.array_equal(getattr(back, name), getattr(pickled, name)), name


def test_from_table_names_missing_columns_and_nulls(pickled):
    table = to_table(pickled)
    with pytest.raises(InputError, match="missing columns") as caught:
        from_table(table.drop_columns(["t", "wz"]), "odometry.parquet")
    assert caught.value.field == "t, wz"
    nulls = pa.array([None] + pickled.cmd_w[1:].tolist(), pa.float64())
    with pytest.raises(InputError, match="null") as caught:
        from_table(table.set_column(15, pa.field("cmd_w", pa.float64()), nulls), "odometry.parquet")
    assert (caught.value.field, caught.value.row) == ("cmd_w", 0)


def test_an_odometry_of_the_wrong_shape_cannot_be_built(pickled):
    with pytest.raises(ValueError, match="Odometry.ori"):
        Odometry(
            pickled.t,
            pickled.pos,
            pickled.ori[:, :3],
            pickled.vel,
            pickled.ang_vel,
            pickled.cmd_v,
            pickled.cmd_w,
        )
    with pytest.raises(ValueError, match="Odometry.cmd_v"):
        Odometry(
            pickled.t,
            pickled.pos,
            pickled.ori,
            pickled.vel,
            pickled.ang_vel,
            pickled.cmd_v[:-1],
            pickled.cmd_w,
        )
