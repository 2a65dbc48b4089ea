"""experiments/fidelity_table.py: the README's fidelity table is read from the runs' own records."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "fidelity_table.py"


def load_script():
    """The script as a module (registered, as its dataclasses need)."""
    if "fidelity_table" not in sys.modules:
        spec = importlib.util.spec_from_file_location("fidelity_table", SCRIPT)
        module = importlib.util.module_from_spec(spec)
        sys.modules["fidelity_table"] = module
        spec.loader.exec_module(module)
    return sys.modules["fidelity_table"]


def as_seed(run: Path, seed: int) -> None:
    """Record ``run`` as made with ``--set hallucinate.seed=SEED`` (the folder's bytes stay the TINY run's)."""
    path = run / "pipeline.json"
    record = json.loads(path.read_text())
    record["config"]["hallucinate"]["seed"] = seed
    record["overrides"] = [o for o in record["overrides"] if not o.startswith("hallucinate.seed=")] + [
        f"hallucinate.seed={seed}"
    ]
    path.write_text(json.dumps(record))


def flip_first_verdict(run: Path) -> None:
    path = run / "filter" / "windows.parquet"
    table = pq.read_table(path)
    accepted = table.column("accepted").to_pylist()
    accepted[0] = not accepted[0]
    pq.write_table(
        table.set_column(table.schema.get_field_index("accepted"), "accepted", pa.array(accepted)), path
    )


def test_two_seeds_make_one_row_with_their_mean_spread_and_disagreement(tiny_run: Path, tmp_path: Path):
    script = load_script()
    runs = tmp_path / "runs"
    runs.mkdir()
    first = Path(shutil.move(tiny_run, runs / "quick-s0"))
    second = Path(shutil.copytree(first, runs / "quick-s1"))
    as_seed(first, 0)
    as_seed(second, 1)
    flip_first_verdict(second)
    accepted = json.loads((first / "filter" / "manifest.json").read_text())["rows"]["accepted"]
    sequences = json.loads((first / "render" / "manifest.json").read_text())["rows"]["sequences"]
    windows = pq.read_metadata(first / "filter" / "windows.parquet").num_rows

    figures = [script.read_run(run) for run in (first, second)]
    assert [f.seed for f in figures] == [0, 1] and all(f.finished for f in figures)
    assert figures[0].overrides == figures[1].overrides  # the seed is not a row's identity
    text = script.table(figures)

    rows = [line for line in text.splitlines() if line.startswith("| 1 |")]
    assert len(rows) == 1, text
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[1] == "`quick`" and cells[3] == "0, 1"
    # identical figures: the spread is zero and each seed's value is the manifest's
    assert cells[4] == f"{accepted:,} ± 0 ({accepted:,} / {accepted:,})"
    assert cells[6] == f"{sequences:,} ± 0 ({sequences:,} / {sequences:,})"
    assert f"seeds 0 and 1: 1 of {windows:,} filter verdicts differ" in text


def test_unfinished_runs_are_named_and_left_out(tiny_run: Path, tmp_path: Path):
    script = load_script()
    (tiny_run / "coverage" / "_COMPLETE").unlink()
    figures = script.read_run(tiny_run)
    assert not figures.finished and figures.accepted is not None
    text = script.table([figures])
    assert "| 1 |" not in text
    assert f"unfinished, left out: {tiny_run.name}" in text


def test_a_folder_that_is_not_a_run_is_refused(tmp_path: Path):
    script = load_script()
    (tmp_path / "runs" / "notes").mkdir(parents=True)
    with pytest.raises(SystemExit, match="no pipeline.json"):
        script.main([str(tmp_path / "runs")])
