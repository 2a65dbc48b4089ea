"""generate / status / skip logic through the real CLI, on a small synthetic recording."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lfhcp_data import __version__
from lfhcp_data.cli import app
from lfhcp_data.kernels import windowing
from lfhcp_data.layout import BUILDING, COMPLETE
from tests.runs import SMALL, STAGES, TINY

pytestmark = pytest.mark.integration  # whole pipeline runs
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def status(run: Path, *extra: str) -> dict:
    result = invoke("status", "--run", str(run), "--json", *SMALL, *extra)
    assert result.exit_code == 0, result.output
    return {s["name"]: s for s in json.loads(result.stdout)["stages"]}


def test_version():
    result = invoke("--version")
    assert result.exit_code == 0 and __version__ in result.stdout


def stage_commands(run: Path, *extra: str) -> list:
    """``lfhcp-data ingest`` then ``lfhcp-data window``: the first two stages, alone."""
    return [invoke(name, "--run", str(run), *SMALL, *extra) for name in ("ingest", "window")]


def test_stage_commands_then_noop_then_changed_parameter_reruns_window_only(tmp_path):
    run = tmp_path / "run"
    nothing = invoke("status", "--run", str(run), *SMALL)
    assert nothing.exit_code == 1 and "no run here" in nothing.output
    for result in stage_commands(run):
        assert result.exit_code == 0, result.output
    s1 = status(run)
    assert (s1["ingest"]["state"], s1["window"]["state"], s1["hallucinate"]["state"]) == (
        "complete",
        "complete",
        "missing",
    )
    assert s1["window"]["rows"]["windows"] == len(windowing.window_bases(1500, 8))
    assert set(s1["window"]["outputs"]) >= {"index.parquet", "windows.zarr/zarr.json"}
    manifests = {n: (run / n / "manifest.json").read_bytes() for n in ("ingest", "window")}

    again = stage_commands(run)
    assert all(r.exit_code == 0 and "skipped" in r.output for r in again)
    assert {n: (run / n / "manifest.json").read_bytes() for n in manifests} == manifests

    assert status(run, "--set", "window.stride=4")["window"]["state"] == "stale"
    for result in stage_commands(run, "--set", "window.stride=4"):
        assert result.exit_code == 0, result.output
    assert (run / "ingest" / "manifest.json").read_bytes() == manifests["ingest"]
    assert (run / "window" / "manifest.json").read_bytes() != manifests["window"]
    s2 = status(run, "--set", "window.stride=4")
    assert s2["window"]["rows"]["windows"] == len(windowing.window_bases(1500, 4))
    # a changed ingest parameter changes every downstream fingerprint
    s3 = status(run, "--set", "window.stride=4", "--set", "ingest.synthetic.seed=7")
    assert all(s3[n]["fingerprint"] != s2[n]["fingerprint"] for n in STAGES)


@pytest.mark.integration
def test_generate_runs_every_stage_then_is_a_noop_and_a_render_change_reruns_only_downstream(tmp_path):
    run = tmp_path / "run"
    first = invoke("generate", "--run", str(run), "--workers", "1", *TINY)
    assert first.exit_code == 0, first.output
    s1 = {k: v for k, v in status(run, *TINY[len(SMALL) :]).items()}
    assert [s1[n]["state"] for n in STAGES] == ["complete"] * len(STAGES)
    before = {n: (run / n / "manifest.json").read_bytes() for n in STAGES}

    again = invoke("generate", "--run", str(run), *TINY)
    assert again.exit_code == 0 and again.output.count("skipped") == len(STAGES)
    assert {n: (run / n / "manifest.json").read_bytes() for n in STAGES} == before

    changed = invoke("generate", "--run", str(run), *TINY, "--set", "render.rows_per_chunk=16")
    assert changed.exit_code == 0, changed.output
    after = {n: (run / n / "manifest.json").read_bytes() for n in STAGES}
    assert [n for n in STAGES if after[n] != before[n]] == ["render", "coverage", "report"]


def test_stage_alone_needs_its_upstream(tmp_path):
    result = invoke("window", "--run", str(tmp_path / "r"), *SMALL)
    assert result.exit_code == 1
    assert "needs 'ingest'" in result.output and "generate" in result.output


def test_bad_config_is_a_clear_error(tmp_path):
    result = invoke("generate", "--run", str(tmp_path / "r"), "--set", "window.strid=2")
    assert result.exit_code == 1
    assert "window.strid" in result.output and "unknown key" in result.output
    assert not (tmp_path / "r").exists()


def test_failure_mid_stage_leaves_no_marker_and_the_next_run_completes(tmp_path, monkeypatch):
    run = tmp_path / "run"
    real = windowing.cut_windows
    calls = {"n": 0}

    def failing(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("injected failure")
        return real(*args, **kwargs)

    import lfhcp_data.stages.window as window_stage

    monkeypatch.setattr(window_stage, "cut_windows", failing)
    assert invoke("ingest", "--run", str(run), *SMALL).exit_code == 0
    with pytest.raises(RuntimeError, match="injected"):
        runner.invoke(
            app,
            ["window", "--run", str(run), *SMALL, "--set", "window.chunk_windows=16"],
            catch_exceptions=False,
        )
    assert not (run / "window" / COMPLETE).exists() and (run / "window" / BUILDING).exists()
    assert not (run / "window" / "windows.zarr").exists()
    assert status(run, "--set", "window.chunk_windows=16")["window"]["state"] == "partial"
    monkeypatch.setattr(window_stage, "cut_windows", real)
    result = invoke("window", "--run", str(run), *SMALL, "--set", "window.chunk_windows=16")
    assert result.exit_code == 0, result.output
    assert "window: resuming" in result.output
    assert status(run, "--set", "window.chunk_windows=16")["window"]["state"] == "complete"


@pytest.mark.integration
def test_kill_9_mid_write_then_rerun_gives_the_same_bytes(tmp_path):
    """A real SIGKILL during the window stage: no marker, and the rerun matches an uninterrupted run."""
    args = [
        "--set",
        "ingest.synthetic.duration_s=120",
        "--set",
        "window.stride=1",
        "--set",
        "window.chunk_windows=256",
    ]
    cli = [sys.executable, "-m", "lfhcp_data.cli"]
    clean = tmp_path / "clean"
    for stage in ("ingest", "window"):
        subprocess.run([*cli, stage, "--run", str(clean), *args], check=True, capture_output=True)

    killed = tmp_path / "killed"
    subprocess.run([*cli, "ingest", "--run", str(killed), *args], check=True, capture_output=True)
    proc = subprocess.Popen(
        [*cli, "window", "--run", str(killed), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + 120
    while not any((killed / "window").glob(".tmp-*")) and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "window" / COMPLETE).exists()
    subprocess.run([*cli, "window", "--run", str(killed), *args], check=True, capture_output=True)
    a = json.loads((clean / "window" / "manifest.json").read_text())
    b = json.loads((killed / "window" / "manifest.json").read_text())
    assert a["fingerprint"] == b["fingerprint"] and a["outputs"] == b["outputs"]


def missing_shards_complement(zarr_root: Path) -> list[int]:
    """Shard indices whose files exist for every array (finished before the kill)."""
    from lfhcp_data.dataset.writer import missing_shards, read_layout

    missing = set(missing_shards(zarr_root))
    return [i for i in range(read_layout(zarr_root).n_shards) if i not in missing]


@pytest.mark.integration
def test_render_killed_mid_run_resumes_only_missing_shards_with_the_uninterrupted_bytes(tmp_path):
    """kill -9 during render, then the same command (with another worker count): the same dataset."""
    import shutil

    args = [
        *TINY,
        "--set",
        "filter.max_loss_ratio=10",
        "--set",
        "sample.samples_per_window=40",
        "--set",
        "render.rows_per_shard=128",
        "--set",
        "render.rows_per_chunk=32",
    ]
    cli = [sys.executable, "-m", "lfhcp_data.cli"]
    clean = tmp_path / "clean"
    subprocess.run(
        [*cli, "generate", "--run", str(clean), "--workers", "1", *args], check=True, capture_output=True
    )

    killed = tmp_path / "killed"
    killed.mkdir()
    for stage in ("ingest", "window", "hallucinate", "filter", "sample"):
        shutil.copytree(clean / stage, killed / stage)
    zarr_root = killed / "render" / "dataset.zarr"
    shards = zarr_root / "scans" / "c"
    proc = subprocess.Popen(
        [*cli, "render", "--run", str(killed), "--workers", "1", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(list(shards.glob("*/0/0"))) < 2:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "render" / COMPLETE).exists()
    finished = [i for i in missing_shards_complement(zarr_root)]
    before = {
        p: p.stat().st_mtime_ns for i in finished for p in zarr_root.glob(f"*/c/{i}/**/*") if p.is_file()
    }
    assert before, "the render was killed before any shard was finished"

    subprocess.run(
        [*cli, "render", "--run", str(killed), "--workers", "2", *args], check=True, capture_output=True
    )
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # finished shards were not redone
    assert (killed / "render" / "manifest.parquet").read_bytes() == (
        clean / "render" / "manifest.parquet"
    ).read_bytes()
    a = json.loads((clean / "render" / "manifest.json").read_text())
    b = json.loads((killed / "render" / "manifest.json").read_text())
    assert a["fingerprint"] == b["fingerprint"] and a["outputs"] == b["outputs"]
