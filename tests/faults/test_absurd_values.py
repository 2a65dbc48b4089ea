"""Issue 13, case 6: physically absurd odometry is refused, a refused ingest writes nothing, and an
empty dataset is never published.

Today ingest accepts positions, velocities and commands of 1e30 (with every position at 1e30,
``generate`` exits 0 with 0 sequences and ``publish`` publishes the empty dataset), and a refused
ingest leaves ``ingest/_BUILDING`` behind, so ``status`` shows "partial" though nothing was read.
The limits are to be configurable with defaults of the robot class; these cases are absurd for
any robot, so they hold whatever the defaults are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.dataset.conftest import build_run
from tests.factories import recording, write_pickle
from tests.faults.support import (
    assert_error_names,
    assert_nothing_half_written,
    assert_refused,
    invoke,
    write_csv,
)

STEPS = 400
ABSURD = 1e30

#: (pickle key, where in it, the field as the pickle's labels name it, the row named)
CASES = [
    ("pos", (123, 0), "pos", 123),
    (
        "pos",
        (slice(None), slice(None)),
        "pos",
        0,
    ),  # every position at 1e30: today 0 sequences and an empty publish
    ("vel", (200, 1), "vel", 200),
    ("ang_vel", (77, 2), "ang_vel", 77),
    ("cmd_vel", (300,), "cmd_vel", 300),
    ("cmd_ang_vel", (5,), "cmd_ang_vel", 5),
]
IDS = ["position", "every-position", "velocity", "angular-rate", "command-v", "command-omega"]


def absurd_recording(path: Path, key: str, where: tuple) -> Path:
    """The test recording with 1e30 at ``where`` of pickle key ``key``, pickled to ``path``."""
    data = recording(STEPS)
    data[key] = data[key].copy()
    data[key][where] = ABSURD
    return write_pickle(path, data)


@pytest.mark.parametrize(("key", "where", "field", "row"), CASES, ids=IDS)
def test_read_source_refuses_an_absurd_value_naming_the_field_and_row(tmp_path, key, where, field, row):
    from lfhcp_data.config.ingest import IngestConfig
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.sources import read_source

    source = absurd_recording(tmp_path / "rec.p", key, where)
    with pytest.raises(LfhcpError) as raised:
        read_source(source, IngestConfig())
    assert_error_names(raised.value, file="rec.p", field=field, row=row)


@pytest.mark.integration  # runs stages through the CLI
@pytest.mark.parametrize(("key", "where", "field", "row"), CASES, ids=IDS)
def test_ingest_refuses_an_absurd_value_and_writes_nothing(tmp_path, key, where, field, row):
    source, run = absurd_recording(tmp_path / "rec.p", key, where), tmp_path / "run"
    assert_refused(invoke("ingest", str(source), "--run", str(run)), file="rec.p", field=field, row=row)
    assert_nothing_half_written(run)


def test_csv_with_an_absurd_position_is_refused_naming_its_column_and_row(tmp_path):
    from lfhcp_data.config.ingest import IngestConfig
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.sources import read_source

    data = recording(STEPS)
    data["pos"] = data["pos"].copy()
    data["pos"][42, 1] = -ABSURD
    with pytest.raises(LfhcpError) as raised:
        read_source(write_csv(tmp_path / "rec.csv", data), IngestConfig())
    assert_error_names(raised.value, file="rec.csv", field="y", row=42)


@pytest.mark.integration  # runs stages through the CLI
def test_a_refused_ingest_leaves_no_ingest_folder(tmp_path):
    """NaN is refused today, but ``ingest/_BUILDING`` stays (status: partial) and the run folder too."""
    data = recording(STEPS)
    data["vel"] = data["vel"].copy()
    data["vel"][10, 0] = np.nan
    source, run = write_pickle(tmp_path / "rec.p", data), tmp_path / "run"
    assert_refused(invoke("ingest", str(source), "--run", str(run)), file="rec.p", field="vel", row=10)
    assert_nothing_half_written(run)


def test_plausible_motion_is_still_accepted(tmp_path):
    """Guard (passes today): the default limits accept the analytic test motion (up to 1.6 m/s, 0.75 rad/s)."""
    from lfhcp_data.config.ingest import IngestConfig
    from lfhcp_data.sources import read_source

    assert len(read_source(write_pickle(tmp_path / "rec.p", recording(STEPS)), IngestConfig()).t) == STEPS


def test_the_real_recording_is_still_accepted(shared_recording):
    """Guard (passes today): the default limits accept the real Jackal recording."""
    from lfhcp_data.config.ingest import IngestConfig
    from lfhcp_data.sources import read_source

    assert len(read_source(shared_recording, IngestConfig()).t) > 20_000


@pytest.fixture
def empty_run(tmp_path: Path) -> Path:
    """A run whose render stage is complete with 0 sequences (what 1e30 positions gave today)."""
    from lfhcp_data.testing.synthetic_dataset import SyntheticSpec

    return build_run(tmp_path / "empty-run", SyntheticSpec(windows=0))


def test_publish_refuses_an_empty_dataset(empty_run, tmp_path):
    from lfhcp_data.dataset.publish import publish_run
    from lfhcp_data.errors import LfhcpError

    dest = tmp_path / "dest"
    with pytest.raises(LfhcpError) as raised:
        publish_run(empty_run, str(dest), "1.0.0", command="test")
    assert "render" in str(raised.value) or str(empty_run) in str(raised.value), raised.value
    assert not (dest / "1.0.0" / "dataset.json").exists()


def test_publish_command_refuses_an_empty_dataset_in_one_error_line(empty_run, tmp_path):
    dest = tmp_path / "dest"
    assert_refused(
        invoke("publish", "--run", str(empty_run), "--to", str(dest), "--version", "1.0.0"),
        file=str(empty_run),
    )
    assert not (dest / "1.0.0" / "dataset.json").exists()
