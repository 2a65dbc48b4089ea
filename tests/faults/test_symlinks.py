"""Issue 13, case 7: readers follow no symlink and read no special file, in a dataset or a run store.

Today a dataset file linked to ``/dev/zero`` makes ``verify`` read forever, a FIFO blocks a reader
in ``open``, and links to files outside the dataset are read by ``verify`` (intact, once the
manifest is rebuilt through the link), the loader and coverage. Every reader must refuse the link
or the special file, naming it. Calls that could hang or eat memory run in a probe (a child
process limited to 1.5 GB of heap and a timeout), so today's failure costs neither the machine nor
the suite more than the timeout.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.faults.support import (
    COMPLETE,
    assert_error_names,
    assert_probe_refused,
    assert_refused,
    invoke,
    probe,
    reseal,
    shard_file,
)
from tests.runs import SMALL

HANG_TIMEOUT_S = 30.0
PEAK_BOUND = (
    1_000_000_000  # bytes of resident memory a refusing reader stays below (an idle probe takes ~0.4 GB)
)
VERIFY = {"verify_dataset": "lfhcp_data.dataset.verify"}
LOADER = {"LfHCPDataset": "lfhcp_data.loader"}
COVERAGE = {
    "dataset_coverage": "lfhcp_data.stages.coverage.stream",
    "CoverageConfig": "lfhcp_data.config.coverage",
}


def link_to_copy_outside(path: Path, outside: Path) -> Path:
    """Move ``path`` (a file or folder) out of its dataset and leave a symlink to it; same bytes."""
    outside.mkdir(parents=True, exist_ok=True)
    target = outside / path.name
    shutil.move(str(path), target)
    path.symlink_to(target, target_is_directory=target.is_dir())
    return target


def link_to(path: Path, special: str) -> None:
    """Replace ``path`` with a symlink to a special file (``/dev/zero``)."""
    path.unlink()
    path.symlink_to(special)


def make_fifo(path: Path) -> None:
    """Replace ``path`` with a named pipe nobody writes to (opening it for reading blocks)."""
    path.unlink()
    os.mkfifo(path)


def assert_verify_reports(result: dict, rel: str) -> None:
    """The probed verify finished within its limits and reported a problem naming ``rel``."""
    assert not result["timed_out"], (
        f"verify did not finish in {HANG_TIMEOUT_S:g} s (it read forever or blocked on a special file)"
    )
    assert "error" not in result, f"verify raised {result.get('error')}: {result.get('message')}"
    assert result["maxrss_bytes"] < PEAK_BOUND, (
        f"verify took {result['maxrss_bytes'] / 1e9:.2f} GB: it read the special file"
    )
    problems = [f"{file}: {problem}" for file, problem in result["problems"]]
    assert not result["ok"] and any(rel in text for text in problems), f"no problem names {rel}: {problems}"
    assert not result["memory_errors"], (
        f"verify read until it ran out of memory (at {result['memory_errors'][:3]})"
    )


# --- special files: verify, the loader and coverage must neither hang nor read them ----------------


@pytest.mark.parametrize(
    "rel", ["README.md", "dataset.zarr/obstacle_kind/c/0/0"], ids=["the-card", "a-shard"]
)
def test_verify_refuses_a_link_to_dev_zero_that_the_manifest_lists_as_empty(dataset, rel):
    """/dev/zero's size is 0, so a manifest row of 0 bytes passes the size check and hashing it never ends."""
    link_to(dataset / rel, "/dev/zero")
    reseal(dataset, empty=[rel])
    assert_verify_reports(
        probe(f"verify_dataset({str(dataset)!r})", VERIFY, timeout=HANG_TIMEOUT_S, trace_memory_errors=True),
        rel,
    )


def test_verify_reports_a_manifest_linked_to_dev_zero(dataset):
    """Guard (passes today: a character device is no file, so the manifest is reported missing)."""
    link_to(dataset / "manifest.parquet", "/dev/zero")
    assert_verify_reports(
        probe(f"verify_dataset({str(dataset)!r})", VERIFY, timeout=HANG_TIMEOUT_S, trace_memory_errors=True),
        "manifest.parquet",
    )


def test_verify_refuses_a_fifo(dataset):
    make_fifo(dataset / "samples.parquet")
    assert_verify_reports(
        probe(f"verify_dataset({str(dataset)!r})", VERIFY, timeout=HANG_TIMEOUT_S, trace_memory_errors=True),
        "samples.parquet",
    )


def test_loader_refuses_a_fifo(dataset):
    make_fifo(dataset / "samples.parquet")
    result = probe(
        f"LfHCPDataset({str(dataset)!r}, split='train')",
        LOADER,
        timeout=HANG_TIMEOUT_S,
        trace_memory_errors=True,
    )
    assert_probe_refused(result, file="samples.parquet")


def test_loader_refuses_a_shard_linked_to_dev_zero(dataset):
    link_to(shard_file(dataset, "scans", 0), "/dev/zero")
    result = probe(
        f"LfHCPDataset({str(dataset)!r}, split='all')[0]",
        LOADER,
        timeout=HANG_TIMEOUT_S,
        trace_memory_errors=True,
    )
    assert_probe_refused(result, file="scans")
    assert result["maxrss_bytes"] < PEAK_BOUND, (
        f"the loader took {result['maxrss_bytes'] / 1e9:.2f} GB: it read /dev/zero"
    )


def test_coverage_refuses_a_shard_linked_to_dev_zero(dataset):
    link_to(shard_file(dataset, "obstacles", 1), "/dev/zero")
    result = probe(
        f"dataset_coverage({str(dataset)!r}, CoverageConfig())",
        COVERAGE,
        timeout=HANG_TIMEOUT_S,
        trace_memory_errors=True,
    )
    assert_probe_refused(result, file="obstacles")
    assert result["maxrss_bytes"] < PEAK_BOUND, (
        f"coverage took {result['maxrss_bytes'] / 1e9:.2f} GB: it read /dev/zero"
    )


# --- links to files outside the dataset: same bytes, so only the link itself is wrong -------------


@pytest.mark.parametrize(
    "rel",
    ["dataset.zarr/scans/c/1/0/0", "samples.parquet", "dataset.zarr/scans"],
    ids=["a-shard", "samples", "an-array-folder"],
)
def test_verify_reports_a_link_outside_the_dataset_even_with_a_rebuilt_manifest(dataset, tmp_path, rel):
    """A linked folder is a guard (passes today: its files are not listed through the link, so they are missing)."""
    from lfhcp_data.dataset.verify import verify_dataset

    link_to_copy_outside(dataset / rel, tmp_path / "elsewhere")
    reseal(dataset)
    report = verify_dataset(str(dataset))
    problems = [f"{p.file}: {p.problem}" for p in report.problems]
    assert not report.ok and any(rel in text for text in problems), (
        f"verify calls a dataset holding a link to outside intact: {problems}"
    )


def test_loader_refuses_samples_linked_outside_the_dataset(dataset, tmp_path):
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    link_to_copy_outside(dataset / "samples.parquet", tmp_path / "elsewhere")
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="train")
    assert_error_names(raised.value, file="samples.parquet")


def test_loader_refuses_a_shard_linked_outside_the_dataset(dataset, tmp_path):
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    link_to_copy_outside(shard_file(dataset, "cmd", 2), tmp_path / "elsewhere")
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="all")[40 * 38]
    assert "cmd" in str(raised.value), f"the error does not name the linked array: {raised.value}"


def test_coverage_refuses_a_shard_linked_outside_the_dataset(dataset, tmp_path):
    from lfhcp_data.config.coverage import CoverageConfig
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.stages.coverage.stream import dataset_coverage

    link_to_copy_outside(shard_file(dataset, "obstacles", 0), tmp_path / "elsewhere")
    with pytest.raises(LfhcpError) as raised:
        dataset_coverage(str(dataset), CoverageConfig())
    assert "obstacles" in str(raised.value), f"the error does not name the linked array: {raised.value}"


def test_coverage_command_refuses_a_linked_samples_table_in_one_error_line(dataset, tmp_path):
    link_to_copy_outside(dataset / "samples.parquet", tmp_path / "elsewhere")
    assert_refused(invoke("coverage", str(dataset), "--workers", "1"), file="samples.parquet")


# --- the run store ----------------------------------------------------------------------------------


@pytest.mark.integration  # runs stages through the CLI
def test_a_stage_refuses_an_upstream_file_linked_outside_the_run(tmp_path):
    """``window`` reads ``ingest/odometry.parquet`` through a link to a copy outside the run today."""
    run = tmp_path / "run"
    assert invoke("ingest", "--run", str(run), *SMALL).code == 0
    link_to_copy_outside(run / "ingest" / "odometry.parquet", tmp_path / "elsewhere")
    assert_refused(invoke("window", "--run", str(run), *SMALL), file="odometry.parquet")
    assert not (run / "window" / COMPLETE).exists()


def test_publish_refuses_a_render_folder_holding_a_link(dataset_run, tmp_path):
    """A shard of the run's render folder linked to its copy outside the run: publish copies it today."""
    link_to_copy_outside(shard_file(dataset_run / "render", "goal", 1), tmp_path / "elsewhere")
    dest = tmp_path / "dest"
    match = assert_refused(
        invoke("publish", "--run", str(dataset_run), "--to", str(dest), "--version", "1.0.0"),
        file=str(dataset_run),
    )
    assert "goal/c/1" in match.group(0), f"the error does not name the linked shard: {match.group(0)}"
    assert not (dest / "1.0.0" / "dataset.json").exists()
