"""The sample stage streams its task parts into fixed row groups: the task split never changes the bytes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lfhcp_data.layout import BUILDING, COMPLETE, SAMPLE_OBSTACLES, SAMPLE_OUTCOMES, SAMPLE_SEQUENCES, SCRATCH
from lfhcp_data.stages import sample
from tests.runs import TINY, invoke, one_worker

pytestmark = pytest.mark.integration  # whole pipeline runs

ARGS = [*TINY, "--set", "filter.max_loss_ratio=10", "--set", "sample.samples_per_window=40"]
UPSTREAM = ("ingest", "window", "hallucinate", "filter")
TABLES = (SAMPLE_SEQUENCES, SAMPLE_OBSTACLES, SAMPLE_OUTCOMES)
SMALL_GROUPS = 64


def run_stage(run: Path, name: str, *extra: str) -> None:
    result = invoke(
        name, "--run", str(run), *ARGS, *one_worker(name), *extra
    )  # inline: no process pool to start
    assert result.exit_code == 0, f"{name} failed:\n{result.output}"


@pytest.fixture(scope="module")
def upstream(tmp_path_factory, one_torch_thread) -> Path:
    """A run with every stage before sample complete (built once for the module)."""
    run = tmp_path_factory.mktemp("upstream") / "run"
    for name in UPSTREAM:
        run_stage(run, name)
    assert all((run / name / COMPLETE).is_file() for name in UPSTREAM)
    return run


def sample_in_copy(upstream: Path, dest: Path, *extra: str) -> Path:
    """Copy the upstream stages into ``dest`` and run ``sample`` there alone."""
    for name in UPSTREAM:
        shutil.copytree(upstream / name, dest / name)
    run_stage(dest, "sample", *extra)
    out = dest / "sample"
    assert (out / COMPLETE).is_file()
    assert not (out / SCRATCH).exists(), "the part files were not removed after the stage completed"
    return out


def group_sizes(path: Path) -> list[int]:
    meta = pq.ParquetFile(path).metadata
    return [meta.row_group(g).num_rows for g in range(meta.num_row_groups)]


def test_the_task_split_never_changes_the_bytes_of_the_three_tables(upstream, tmp_path, monkeypatch):
    monkeypatch.setattr(sample, "ROW_GROUP_ROWS", SMALL_GROUPS)  # the driver concatenates in this process
    one = sample_in_copy(upstream, tmp_path / "per64")  # windows_per_task: the default 64
    many = sample_in_copy(upstream, tmp_path / "per3", "--set", "sample.windows_per_task=3")

    for name in TABLES:
        assert (one / name).read_bytes() == (many / name).read_bytes(), f"{name} differs between task splits"
        sizes = group_sizes(one / name)
        assert all(n == SMALL_GROUPS for n in sizes[:-1]) and 0 < sizes[-1] <= SMALL_GROUPS, (name, sizes)
    assert len(group_sizes(one / SAMPLE_OBSTACLES)) > 1
    windows = pq.read_table(one / SAMPLE_OUTCOMES)
    assert windows.num_rows > 3 * 2  # windows_per_task=3 really made several tasks
    assert windows.column("window_id").to_pylist() == list(range(windows.num_rows))
    sequences = pq.read_table(one / SAMPLE_SEQUENCES)
    assert sequences.column("candidate_id").to_pylist() == list(
        range(sequences.num_rows)
    )  # global ids, in order
    obstacle_ids = pq.read_table(one / SAMPLE_OBSTACLES, columns=["candidate_id"]).column(0).to_numpy()
    assert (obstacle_ids[1:] >= obstacle_ids[:-1]).all() and obstacle_ids.max() < sequences.num_rows

    a, b = (json.loads((d / "manifest.json").read_text()) for d in (one, many))
    assert a["fingerprint"] != b["fingerprint"]  # another configuration ...
    assert (
        a["outputs"] == b["outputs"] and a["rows"] == b["rows"] and a["counts"] == b["counts"]
    )  # ... same data


def test_row_group_size_changes_only_the_layout_not_the_rows(upstream, tmp_path, monkeypatch):
    default = sample_in_copy(upstream, tmp_path / "default", "--set", "sample.windows_per_task=5")
    assert sample.ROW_GROUP_ROWS == 65_536
    monkeypatch.setattr(sample, "ROW_GROUP_ROWS", SMALL_GROUPS)
    small = sample_in_copy(upstream, tmp_path / "small", "--set", "sample.windows_per_task=5")
    for name in TABLES:
        assert group_sizes(default / name) == [pq.ParquetFile(default / name).metadata.num_rows]
        assert len(group_sizes(small / name)) > 1
        assert pq.read_table(default / name).equals(pq.read_table(small / name))


def test_a_run_killed_after_writing_the_tables_drops_its_parts_on_resume(upstream, tmp_path):
    out = sample_in_copy(upstream, tmp_path / "run")
    reference = {name: (out / name).read_bytes() for name in TABLES}
    fingerprint = (out / COMPLETE).read_text().strip()
    (out / COMPLETE).unlink()  # as if killed between the tables and the commit, parts still there
    (out / "manifest.json").unlink()
    (out / BUILDING).write_text(fingerprint)
    (out / SCRATCH).mkdir()
    (out / SCRATCH / "task-000000-0.parquet").write_bytes(b"left over")
    run_stage(tmp_path / "run", "sample")
    assert not (out / SCRATCH).exists() and (out / COMPLETE).is_file()
    assert {name: (out / name).read_bytes() for name in TABLES} == reference
    assert all(
        not o["path"].startswith(SCRATCH) for o in json.loads((out / "manifest.json").read_text())["outputs"]
    )


def test_with_several_filter_draws_a_window_takes_the_points_of_its_first_accepted_draw_only(
    upstream, tmp_path
):
    run = tmp_path / "run"
    for name in ("ingest", "window", "hallucinate"):
        shutil.copytree(upstream / name, run / name)
    draws = ("--set", "filter.draws_per_window=3")
    run_stage(run, "filter", *draws)
    run_stage(run, "sample", *draws)
    slots = pq.read_table(run / "filter" / "windows.parquet").to_pylist()
    first = {}
    for row in slots:
        if row["accepted"]:
            first[row["window_id"]] = min(first.get(row["window_id"], row["sample"]), row["sample"])
    points = pq.read_table(run / "filter" / "critical_points.parquet").to_pylist()
    expected = {
        w: sum(1 for p in points if p["window_id"] == w and p["sample"] == s) for w, s in first.items()
    }
    assert any(sum(1 for r in slots if r["window_id"] == w and r["accepted"]) > 1 for w in first), (
        "no window with two accepted draws"
    )
    sequences = pq.read_table(run / "sample" / SAMPLE_SEQUENCES).to_pylist()
    got = {r["window_id"]: r["n_critical"] for r in sequences if r["kind"] == "critical"}
    assert got == {w: n for w, n in expected.items() if w in got} and set(got) <= set(first)


def test_coverage_guided_sampling_is_independent_of_the_task_split_and_beats_the_first_draws(
    upstream, tmp_path
):
    guided = (
        "--set",
        "sample.selection=coverage",
        "--set",
        "sample.pool_factor=3",
        "--set",
        "sample.samples_per_window=6",
    )
    one = sample_in_copy(upstream, tmp_path / "per64", *guided)
    many = sample_in_copy(upstream, tmp_path / "per3", *guided, "--set", "sample.windows_per_task=3")
    for name in TABLES:
        assert (one / name).read_bytes() == (many / name).read_bytes(), f"{name} differs between task splits"
    manifest = json.loads((one / "manifest.json").read_text())
    curves = manifest["extra"]["selection_curves"]
    assert [s for s, _ in curves["random"]] == [1, 2, 5, 6] == [s for s, _ in curves["coverage"]]
    assert curves["coverage"][-1][1] >= curves["random"][-1][1] > 0
    sequences = pq.read_table(one / SAMPLE_SEQUENCES).to_pylist()
    critical = [r for r in sequences if r["kind"] == "critical"]
    assert max(r["draw"] for r in critical) >= 6 and all(0 <= r["draw"] < 18 for r in critical)
    plain = sample_in_copy(upstream, tmp_path / "random", "--set", "sample.samples_per_window=6")
    outcomes = [pq.read_table(d / SAMPLE_OUTCOMES) for d in (one, plain)]
    assert outcomes[0].equals(outcomes[1])  # the same windows kept and dropped, the same counts
