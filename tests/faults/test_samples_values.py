"""Issue 13, case 9: ``samples.parquet``'s values are checked, not only its schema.

One row of the table gets an out-of-range ``sequence_id``, a negative ``base_step`` or an absurd
``window_id`` and the dataset is resealed (manifest and dataset.json rebuilt), so only the value is
wrong. ``verify`` must report it naming the table and the column, and ``LfHCPDataset`` (whose
splits the values drive) must refuse it as an InputError naming the file, the column and the row.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tests.faults.support import assert_error_names, replace_samples, reseal

ROW = 4  # the first of window 1's four sequences (rows 4 .. 7)
#: (column, value at ROW): outside 0..n-1; before the recording's start; below 0; beyond any
#: recording's window count (one window per 50 Hz step for 2.9 billion years).
CASES = [("sequence_id", 999), ("base_step", -3), ("window_id", -1), ("window_id", 2**62)]
IDS = ["sequence_id-out-of-range", "negative-base_step", "negative-window_id", "absurd-window_id"]


def damage(folder, column: str, value: int) -> None:
    """Set ``column`` at ROW (for base_step, at every row of ROW's window: a window has one origin), then reseal."""
    table = pq.read_table(folder / "samples.parquet")
    values = table.column(column).to_numpy().copy()
    window = table.column("window_id").to_numpy()
    values[window == window[ROW] if column == "base_step" else ROW] = value
    replace_samples(
        folder,
        table.set_column(
            table.schema.get_field_index(column),
            table.schema.field(column),
            pa.array(values, table.schema.field(column).type),
        ),
    )
    reseal(folder)


@pytest.mark.parametrize(("column", "value"), CASES, ids=IDS)
def test_verify_reports_an_out_of_range_value(dataset, column, value):
    """sequence_id is a guard (verify checks it is 0 .. n-1 today); the other columns pass verify today."""
    from lfhcp_data.dataset.verify import verify_dataset

    damage(dataset, column, value)
    report = verify_dataset(str(dataset))
    named = [p for p in report.problems if "samples.parquet" in p.file and column in p.problem]
    assert named, (
        f"verify does not report {column} = {value} in samples.parquet: {[(p.file, p.problem) for p in report.problems]}"
    )


@pytest.mark.parametrize(("column", "value"), CASES, ids=IDS)
def test_loader_refuses_an_out_of_range_value_naming_the_row(dataset, column, value):
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    damage(dataset, column, value)
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="train")
    assert_error_names(raised.value, file="samples.parquet", field=column, row=ROW)


def test_loader_accepts_the_values_of_a_real_dataset(dataset):
    """Guard (passes today): the checks accept what the writer wrote (48 sequences, 12 windows)."""
    from lfhcp_data.loader import LfHCPDataset

    loader = LfHCPDataset(dataset, split="all")
    assert len(loader.sequences) == 48 and np.array_equal(loader.windows, np.arange(12))
