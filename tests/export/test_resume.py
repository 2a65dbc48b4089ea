"""Exports resume after a failure or a SIGKILL to the bytes of an uninterrupted export; refusals; other filesystems."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import fsspec
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.export import HfOptions, LeRobotOptions, export_dataset
from lfhcp_data.export.record import RECORD_FILE
from tests.export.conftest import tree

REPO = Path(__file__).resolve().parents[2]
OPTIONS = {
    "lerobot": LeRobotOptions(data_files_size_in_mb=1),
    "hf": HfOptions(row_group_mb=1, row_groups_per_file=2),
}


@pytest.fixture(scope="module")
def clean(split_dataset: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, bytes]]:
    """Each format's uninterrupted export, as a tree of bytes."""
    out = {}
    for fmt, options in OPTIONS.items():
        dest = tmp_path_factory.mktemp(f"clean-{fmt}") / "out"
        export_dataset(split_dataset, fmt, str(dest), options=options)
        out[fmt] = tree(dest)
    return out


@pytest.mark.parametrize("fmt", ["lerobot", "hf"])
def test_a_failed_export_resumes_to_the_same_bytes(
    fmt: str, split_dataset: str, clean: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    module = __import__(f"lfhcp_data.export.{fmt}", fromlist=["write_parquet"])
    real, calls = module.write_parquet, []

    def failing(*args, **kwargs):
        calls.append(args[1])
        if len(calls) == 4:
            raise OSError("disk gone")
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "write_parquet", failing)
    with pytest.raises(OSError, match="disk gone"):
        export_dataset(split_dataset, fmt, str(tmp_path / "out"), options=OPTIONS[fmt])
    monkeypatch.setattr(module, "write_parquet", real)
    record = json.loads((tmp_path / "out" / RECORD_FILE).read_text())
    assert not record["complete"] and 0 < len(record["files"]) <= 3
    summary = export_dataset(split_dataset, fmt, str(tmp_path / "out"), options=OPTIONS[fmt])
    assert summary.status == "resumed" and summary.reused == len(record["files"])
    assert tree(tmp_path / "out") == clean[fmt]


CHILD = textwrap.dedent("""
    import sys, time
    from lfhcp_data.export import lerobot, LeRobotOptions, export_dataset
    real = lerobot.write_parquet
    def slow(*args, **kwargs):
        time.sleep(0.3)
        return real(*args, **kwargs)
    lerobot.write_parquet = slow
    export_dataset(sys.argv[1], "lerobot", sys.argv[2], options=LeRobotOptions(data_files_size_in_mb=1))
""")


def test_a_killed_export_resumes_to_the_same_bytes(split_dataset: str, clean: dict, tmp_path: Path):
    """SIGKILL mid-export (the child writes slowly so the kill lands between and inside files)."""
    dest = tmp_path / "out"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, split_dataset, str(dest)],
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and child.poll() is None:
            record = dest / RECORD_FILE
            if record.is_file() and len(json.loads(record.read_text())["files"]) >= 4:
                break
            time.sleep(0.05)
        assert child.poll() is None, "the export finished before it could be killed"
        time.sleep(0.15)
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(30)
    assert not json.loads((dest / RECORD_FILE).read_text())["complete"]
    assert export_dataset(split_dataset, "lerobot", str(dest), options=OPTIONS["lerobot"]).status == "resumed"
    assert tree(dest) == clean["lerobot"]


def test_a_complete_export_is_left_alone(split_dataset: str, tmp_path: Path):
    export_dataset(split_dataset, "hf", str(tmp_path / "out"), options=OPTIONS["hf"])
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "out").rglob("*") if p.is_file()}
    summary = export_dataset(split_dataset, "hf", str(tmp_path / "out"), options=OPTIONS["hf"])
    assert (summary.status, summary.written) == ("unchanged", 0)
    assert stamps == {p: p.stat().st_mtime_ns for p in (tmp_path / "out").rglob("*") if p.is_file()}


def test_a_lost_file_of_a_complete_export_is_written_again(split_dataset: str, clean: dict, tmp_path: Path):
    export_dataset(split_dataset, "lerobot", str(tmp_path / "out"), options=OPTIONS["lerobot"])
    (tmp_path / "out/data/chunk-000/file-002.parquet").unlink()
    summary = export_dataset(split_dataset, "lerobot", str(tmp_path / "out"), options=OPTIONS["lerobot"])
    assert (
        summary.status == "resumed" and summary.written == 2 + 4
    )  # that file, its episodes file, and the metadata
    assert tree(tmp_path / "out") == clean["lerobot"]


def test_refusals(split_dataset: str, tmp_path: Path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy/notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and holds no lfhcp-data export"):
        export_dataset(split_dataset, "hf", str(tmp_path / "busy"))
    export_dataset(split_dataset, "hf", str(tmp_path / "other"), options=OPTIONS["hf"])
    with pytest.raises(InputError, match="holds another export.*format 'hf', not 'lerobot'"):
        export_dataset(split_dataset, "lerobot", str(tmp_path / "other"))
    with pytest.raises(InputError, match="holds another export.*options"):
        export_dataset(split_dataset, "hf", str(tmp_path / "other"), options=HfOptions(row_group_mb=2))
    with pytest.raises(InputError, match="lies inside the published dataset version"):
        export_dataset(split_dataset, "hf", f"{split_dataset}/hf")
    with pytest.raises(InputError, match="csv: export format: no export format of that name"):
        export_dataset(split_dataset, "csv", str(tmp_path / "x"))
    with pytest.raises(InputError, match="are not options of the hf format"):
        export_dataset(split_dataset, "hf", str(tmp_path / "x"), options=LeRobotOptions())
    with pytest.raises(InputError, match="missing: not a published lfhcp dataset"):
        export_dataset(str(tmp_path / "busy"), "hf", str(tmp_path / "y"))


def _remote_tree(fs: fsspec.AbstractFileSystem, root: str) -> dict[str, bytes]:
    return {path[len(root) + 1 :]: fs.cat_file(path) for path in sorted(fs.find(root))}


def test_export_to_memory_is_byte_identical(split_dataset: str, clean: dict):
    url = "memory://lfhcp-export-test/lerobot"
    try:
        export_dataset(split_dataset, "lerobot", url, options=OPTIONS["lerobot"])
        fs = fsspec.filesystem("memory")
        assert _remote_tree(fs, "/lfhcp-export-test/lerobot") == clean["lerobot"]
    finally:
        fsspec.filesystem("memory").rm("/lfhcp-export-test", recursive=True)


@pytest.mark.integration
def test_export_to_s3_is_byte_identical(split_dataset: str, clean: dict, s3_server: dict):
    import s3fs

    export_dataset(
        split_dataset, "hf", "s3://lfhcp/exports/hf", dest_options=s3_server, options=OPTIONS["hf"]
    )
    fs = s3fs.S3FileSystem(**s3_server)
    assert _remote_tree(fs, "lfhcp/exports/hf") == clean["hf"]


def test_leftover_temporaries_of_a_killed_writer_are_dropped(
    split_dataset: str, clean: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    from lfhcp_data.export import lerobot

    def broken(*args, **kwargs):
        raise OSError("killed")

    monkeypatch.setattr(lerobot, "write_parquet", broken)
    with pytest.raises(OSError):
        export_dataset(split_dataset, "lerobot", str(tmp_path / "out"), options=OPTIONS["lerobot"])
    monkeypatch.undo()
    assert (
        json.loads((tmp_path / "out" / RECORD_FILE).read_text())["files"] == {}
    )  # the folder is claimed before any data file
    (tmp_path / "out/data/chunk-000").mkdir(parents=True)
    (tmp_path / "out/data/chunk-000/.tmp-host-99-file-000.parquet").write_bytes(b"half a file")
    (tmp_path / "out/.tmp-host-99-.lfhcp-export.json").write_text("{")
    export_dataset(split_dataset, "lerobot", str(tmp_path / "out"), options=OPTIONS["lerobot"])
    assert tree(tmp_path / "out") == clean["lerobot"]
