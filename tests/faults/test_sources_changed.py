"""Issue 13, case 4: a recording edited after ingest makes ingest stale; ``ingest --run R`` re-reads it.

Today a run reuses its recorded sources' hashes without looking at the files again, so after
``x + 3 m`` status says complete and ``ingest --run R`` (no SOURCE) skips.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.factories import recording, write_pickle
from tests.faults.support import invoke, write_csv

pytestmark = pytest.mark.integration  # every test runs ingest (and window) through the CLI

STEPS = 400  # 8 s at 50 Hz, more than one window
SHIFT_M = 3.0
WRITERS = {"pickle": (write_pickle, "rec.p"), "csv": (write_csv, "rec.csv")}


def ingest_state(run: Path) -> str:
    """The ingest stage's state as ``status --json`` reports it."""
    outcome = invoke("status", "--run", str(run), "--json")
    assert outcome.code == 0, outcome.output
    return {s["name"]: s["state"] for s in json.loads(outcome.output[outcome.output.index("{") :])["stages"]}[
        "ingest"
    ]


def ingested_x(run: Path) -> np.ndarray:
    """The x column (T,) m of the run's ``odometry.parquet``."""
    return pq.read_table(run / "ingest" / "odometry.parquet", columns=["x"]).column(0).to_numpy()


@pytest.fixture(params=sorted(WRITERS))
def edited_run(request, tmp_path: Path) -> tuple[Path, Path, dict[str, np.ndarray], np.ndarray]:
    """A run ingested from a recording file, then the file rewritten with x + 3 m (same name, same size class)."""
    write, name = WRITERS[request.param]
    data, source, run = recording(STEPS), tmp_path / name, tmp_path / "run"
    write(source, data)
    first = invoke("ingest", str(source), "--run", str(run))
    assert first.code == 0, first.output
    before = ingested_x(run)
    assert ingest_state(run) == "complete"
    shifted = {**data, "pos": data["pos"] + np.array([SHIFT_M, 0, 0], np.float32)}
    write(source, shifted)
    return run, source, shifted, before


def test_status_says_ingest_is_stale_after_its_recording_changed(edited_run):
    run, *_ = edited_run
    assert ingest_state(run) == "stale", "status still calls ingest complete after its recording was edited"


def test_ingest_without_source_rereads_a_changed_recording(edited_run):
    run, _, _, before = edited_run
    again = invoke("ingest", "--run", str(run))
    assert again.code == 0, again.output
    assert "skipped" not in again.output, f"ingest skipped a recording that changed: {again.output}"
    np.testing.assert_allclose(ingested_x(run), before + SHIFT_M, rtol=0, atol=1e-5)
    assert ingest_state(run) == "complete"


def test_touching_a_recording_without_changing_it_keeps_ingest_complete(tmp_path):
    """Guard (passes today): a re-check of the sources must not re-run ingest for a new mtime alone."""
    source, run = write_pickle(tmp_path / "rec.p", recording(STEPS)), tmp_path / "run"
    assert invoke("ingest", str(source), "--run", str(run)).code == 0
    manifest = (run / "ingest" / "manifest.json").read_bytes()
    later = source.stat().st_mtime_ns + 5_000_000_000
    os.utime(source, ns=(later, later))
    assert ingest_state(run) == "complete"
    again = invoke("ingest", "--run", str(run))
    assert again.code == 0 and "skipped" in again.output, again.output
    assert (run / "ingest" / "manifest.json").read_bytes() == manifest
