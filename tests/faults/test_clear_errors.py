"""Issue 13, "clear errors instead of tracebacks": every refusal is one ``error:`` line in the house
format naming the right file and field, exits non-zero, prints no traceback and leaves nothing
half-written (no stage folder of a stage that never started, no ``.tmp-*``, no ``.lock``-only run).

ENOSPC is simulated in-process: ``os.fsync``, which every atomic write on disk calls (file and
folder), raises ``OSError(ENOSPC)`` at a chosen call, as a full disk does at fsync or close. The
read-only run folder is real: its write bits are cleared, and a child run as root first drops
CAP_DAC_OVERRIDE so that root obeys them too.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr
from zarr.storage import LocalStore

from tests.faults.support import (
    COMPLETE,
    TINY,
    array_meta,
    assert_error_names,
    assert_nothing_half_written,
    assert_refused,
    drop_write_override,
    invoke,
    rehash_stage_manifest,
    replace_samples,
    run_cli,
    temporaries,
    write_array_meta,
)
from tests.runs import SMALL

# --- configuration ------------------------------------------------------------------------------------


def test_a_single_nested_override_is_applied():
    """``--set coverage.r.resolution=0.05`` fails today with "quick.toml: coverage.r.low: Field required"."""
    from lfhcp_data.config.coverage import TABLE_I
    from lfhcp_data.config.pipeline import load_pipeline

    r = load_pipeline("quick", ["coverage.r.resolution=0.05"]).config.coverage.r
    low, high, _ = TABLE_I["r"]
    assert (r.low, r.high, r.resolution) == (low, high, 0.05)


def test_a_single_nested_override_changes_the_coverage_fingerprint_only(tmp_path):
    """Through the CLI: ``status`` accepts the override, and it changes only what depends on coverage."""

    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.config.run_pipeline import RunPipeline
    from lfhcp_data.store.run import RunDir

    (tmp_path / "run").mkdir()  # status needs a run: one that has recorded its pipeline and run nothing yet
    RunDir(tmp_path / "run").record_pipeline(RunPipeline.of(load_pipeline("quick", SMALL[1::2])))

    def fingerprints(*extra: str) -> dict[str, str]:
        outcome = invoke("status", "--run", str(tmp_path / "run"), "--json", *SMALL, *extra)
        assert outcome.code == 0 and outcome.exception is None, outcome.output
        return {
            s["name"]: s["fingerprint"]
            for s in json.loads(outcome.output[outcome.output.index("{") :])["stages"]
        }

    default, finer = fingerprints(), fingerprints("--set", "coverage.r.resolution=0.05")
    assert [name for name in default if default[name] != finer[name]] == ["coverage", "report"]


NON_FINITE_KEYS = [
    "filter.absolute_loss_keep",
    "hallucinate.decoder.max_velocity",
]  # keys that accept inf today


@pytest.mark.parametrize("key", NON_FINITE_KEYS)
@pytest.mark.parametrize("literal", ["inf", "-inf", "nan"])
def test_a_non_finite_override_is_refused_naming_the_key(key, literal):
    """inf passes validation today (then breaks the fingerprint's JSON); nan and -inf are guards on these keys."""
    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.errors import InputError

    with pytest.raises(InputError) as raised:
        load_pipeline("quick", [f"{key}={literal}"])
    assert_error_names(raised.value, file="--set", field=key)


def toml_file(path: Path, table: str, key: str, literal: str) -> Path:
    """A pipeline file setting one key (every other value is the default)."""
    path.write_text(f"[{table}]\n{key} = {literal}\n")
    return path


@pytest.mark.parametrize("key", NON_FINITE_KEYS)
def test_inf_in_a_pipeline_file_is_refused_naming_the_file_and_key(tmp_path, key):
    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.errors import InputError

    table, name = key.rsplit(".", 1)
    path = toml_file(tmp_path / "mine.toml", table, name, "inf")
    with pytest.raises(InputError) as raised:
        load_pipeline(path)
    assert_error_names(raised.value, file="mine.toml", field=key)


@pytest.mark.parametrize("where", ["--set", "toml"])
def test_generate_with_inf_is_refused_and_leaves_no_lock_only_run(tmp_path, where):
    """Today: a JSON serialisation traceback, and a run folder holding only ``.lock``."""
    run = tmp_path / "run"
    if where == "--set":
        outcome = invoke("generate", "--run", str(run), "--set", "filter.absolute_loss_keep=inf")
        file = "--set"
    else:
        outcome = invoke(
            "generate",
            "--run",
            str(run),
            "--pipeline",
            str(toml_file(tmp_path / "mine.toml", "filter", "absolute_loss_keep", "inf")),
        )
        file = "mine.toml"
    assert_refused(outcome, file=file, field="filter.absolute_loss_keep")
    assert not run.exists(), (
        f"a refused configuration left {sorted(p.name for p in run.iterdir())} in a new run folder"
    )


@pytest.mark.parametrize("where", ["--set", "toml"])
def test_a_seed_beyond_64_bits_is_refused_at_configuration_time(tmp_path, where):
    """Today sample.seed = 2**64 is accepted, and render fails 48 s later with an OverflowError (the seed column is uint64)."""
    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.errors import InputError

    with pytest.raises(InputError) as raised:
        if where == "--set":
            load_pipeline("quick", [f"sample.seed={2**64}"])
        else:
            load_pipeline(toml_file(tmp_path / "mine.toml", "sample", "seed", str(2**64)))
    assert_error_names(raised.value, file="--set" if where == "--set" else "mine.toml", field="sample.seed")


def test_status_refuses_a_seed_beyond_64_bits_in_one_error_line(tmp_path):
    assert_refused(
        invoke("status", "--run", str(tmp_path / "run"), "--set", f"sample.seed={2**64}"),
        file="--set",
        field="sample.seed",
    )


def test_a_pipeline_file_that_is_not_utf8_is_refused_naming_it(tmp_path):
    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.errors import InputError

    path = tmp_path / "latin1.toml"
    path.write_bytes("# réglages du café\n[window]\nstride = 4\n".encode("latin-1"))
    with pytest.raises(InputError) as raised:
        load_pipeline(path)
    assert_error_names(raised.value, file="latin1.toml")
    assert_refused(
        invoke("status", "--run", str(tmp_path / "run"), "--pipeline", str(path)), file="latin1.toml"
    )


@pytest.mark.parametrize("where", ["--set", "toml"])
def test_a_boolean_for_an_integer_is_refused_not_read_as_1(tmp_path, where):
    """``window.stride=true`` is read as stride 1 today."""
    from lfhcp_data.config.pipeline import load_pipeline
    from lfhcp_data.errors import InputError

    with pytest.raises(InputError) as raised:
        if where == "--set":
            load_pipeline("quick", ["window.stride=true"])
        else:
            load_pipeline(toml_file(tmp_path / "mine.toml", "window", "stride", "true"))
    assert_error_names(raised.value, file="--set" if where == "--set" else "mine.toml", field="window.stride")


def test_an_unknown_device_is_refused_before_any_stage_runs(tmp_path):
    """Today ingest and window run first, then hallucinate stops with a StageError without a Fix."""
    run = tmp_path / "run"
    match = assert_refused(invoke("generate", "--run", str(run), "--device", "foo", *SMALL), file="--device")
    assert "foo" in match.group(0)
    assert_nothing_half_written(run)


# --- the run folder: a lock that is a folder, a full disk, no write permission, a rename ------------


def test_a_lock_that_is_a_directory_is_refused_in_one_error_line(tmp_path):
    run = tmp_path / "run"
    (run / ".lock").mkdir(parents=True)
    assert_refused(invoke("ingest", "--run", str(run), *SMALL), file=".lock")
    assert sorted(p.name for p in run.iterdir()) == [".lock"] and not any((run / ".lock").iterdir())


def count_fsyncs(monkeypatch, command: list[str]) -> int:
    """How many times ``command`` (in-process) calls os.fsync; it must succeed."""
    real, calls = os.fsync, []

    def counting(fd):
        calls.append(fd)
        return real(fd)

    monkeypatch.setattr(os, "fsync", counting)
    outcome = invoke(*command)
    monkeypatch.setattr(os, "fsync", real)
    assert outcome.code == 0, outcome.output
    return len(calls)


@pytest.mark.integration  # runs stages through the CLI
@pytest.mark.parametrize("stage", ["ingest", "window"])
@pytest.mark.parametrize("at", ["first", "last"])
def test_a_full_disk_is_one_error_line_and_the_same_command_then_resumes(tmp_path, monkeypatch, stage, at):
    """ENOSPC at the first or last fsync of a stage: today a raw OSError traceback (resume was safe)."""
    upstream, counted, run = tmp_path / "upstream", tmp_path / "counted", tmp_path / "run"
    upstream.mkdir()
    if stage == "window":
        assert invoke("ingest", "--run", str(upstream), *SMALL).code == 0
    shutil.copytree(upstream, counted)
    shutil.copytree(upstream, run)
    total = count_fsyncs(monkeypatch, [stage, "--run", str(counted), *SMALL])
    assert total >= 1, "the stage never fsyncs: the injection point is gone"
    nth = 1 if at == "first" else total
    real, calls = os.fsync, []

    def full_disk(fd):
        calls.append(fd)
        if len(calls) == nth:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd)

    monkeypatch.setattr(os, "fsync", full_disk)
    outcome = invoke(stage, "--run", str(run), *SMALL)
    monkeypatch.setattr(os, "fsync", real)
    assert_refused(outcome, file=str(run))
    assert not temporaries(run), f"the failed write left {temporaries(run)}"
    again = invoke(stage, "--run", str(run), *SMALL)
    assert again.code == 0 and again.exception is None, again.output
    assert (run / stage / COMPLETE).is_file()


def _read_only(root: Path) -> None:
    """Clear every write bit of ``root`` and everything under it."""
    for path in [root, *root.rglob("*")]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def _writable(root: Path) -> None:
    """Give the owner back the write bit everywhere under ``root``."""
    for path in [root, *root.rglob("*")]:
        path.chmod(path.stat().st_mode | stat.S_IWUSR)


@pytest.mark.integration  # runs stages through the CLI
def test_a_read_only_run_folder_is_one_error_line_and_resumes_once_writable(tmp_path):
    """Today a raw PermissionError traceback."""
    probe_dir = tmp_path / "probe"
    probe_dir.mkdir()
    probe_dir.chmod(0o555)
    try:
        writable = (
            subprocess.run(
                [sys.executable, "-c", f"open({str(probe_dir / 'x')!r}, 'w')"],
                preexec_fn=drop_write_override,
                capture_output=True,
            ).returncode
            == 0
        )
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"cannot take away this user's right to write a read-only folder here ({exc})")
    if writable:
        pytest.skip("this user writes read-only folders (root without a way to drop CAP_DAC_OVERRIDE)")

    run = tmp_path / "run"
    assert invoke("ingest", "--run", str(run), *SMALL).code == 0
    _read_only(run)
    try:
        outcome = run_cli("window", "--run", str(run), *SMALL, preexec_fn=drop_write_override)
    finally:
        _writable(run)
    assert_refused(outcome, file=str(run))
    assert not (run / "window").exists() and not temporaries(run)
    again = invoke("window", "--run", str(run), *SMALL)
    assert again.code == 0 and again.exception is None, again.output


def _under_upstream(run: Path, file: str) -> bool:
    """Whether ``file`` lies in a stage folder render reads (blaming an input that is not the problem)."""
    return any(
        file.startswith(str(run / stage)) for stage in ("ingest", "window", "hallucinate", "filter", "sample")
    )


@pytest.mark.integration
def test_renaming_the_run_before_a_shard_task_reads_is_an_error_about_the_run(tiny_run, monkeypatch):
    """The run folder is renamed as render's first shard task starts. Today the task reports its
    input ``sample/obstacles.parquet`` as missing and says to re-run the stage that writes it."""
    import lfhcp_data.stages.render as render_stage

    run = tiny_run("sample")
    real, calls = render_stage.render_shard, []

    def rename_then_render(task):
        if not calls:
            run.rename(run.with_name("moved"))
        calls.append(task)
        return real(task)

    monkeypatch.setattr(render_stage, "render_shard", rename_then_render)
    outcome = invoke("render", "--run", str(run), *TINY, "--workers", "1")
    assert calls, "render never started a shard task: the injection point is gone"
    match = assert_refused(outcome, file=str(run))
    assert not _under_upstream(run, match["file"]), (
        f"the error blames an input file, not the moved run folder: {match.group(0)}"
    )
    assert not run.exists(), (
        f"files recreated at the old path: {sorted(p.relative_to(run).as_posix() for p in run.rglob('*'))[:10]}"
    )


@pytest.mark.integration
def test_renaming_the_run_as_a_shard_is_written_recreates_nothing_at_the_old_path(tiny_run, monkeypatch):
    """The run folder is renamed just before the first shard file is written. Today the atomic
    write creates the missing parents, so shard files appear at the old path."""
    from lfhcp_data.store import atomic

    run = tiny_run("sample")
    moved = run.with_name("moved")
    real, calls = atomic.write_bytes, []

    def rename_then_write(path, *args, **kwargs):
        if "/c/" in str(path) and str(path).startswith(str(run / "render" / "dataset.zarr")) and not calls:
            calls.append(path)
            run.rename(moved)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(atomic, "write_bytes", rename_then_write)
    outcome = invoke("render", "--run", str(run), *TINY, "--workers", "1")
    assert calls, "render never wrote a shard file through atomic.write_bytes: the injection point is gone"
    assert_refused(outcome, file=str(run))
    assert not run.exists(), (
        f"files recreated at the old path: {sorted(p.relative_to(run).as_posix() for p in run.rglob('*'))[:10]}"
    )
    assert not (moved / "render" / COMPLETE).exists()


# --- training on non-finite windows -----------------------------------------------------------------

FIRST_BAD_WINDOW = 17


@pytest.mark.integration
@pytest.mark.parametrize("value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_windows_are_refused_before_training_naming_the_file_and_row(tiny_run, value):
    """Windows 17.. holding NaN or inf (a window stage of another version, or a damaged run) reach
    the decoder today and stop training with "obstacle_centres holds NaN or inf", naming no file or row."""
    run = tiny_run("window")
    array = zarr.open_array(store=LocalStore(str(run / "window" / "windows.zarr" / "encoder")), mode="r+")
    windows = np.asarray(array[FIRST_BAD_WINDOW:])
    windows[:, 100, 2] = value
    array[FIRST_BAD_WINDOW:] = windows
    rehash_stage_manifest(run / "window")
    match = assert_refused(
        invoke("hallucinate", "--run", str(run), *TINY),
        file="windows.zarr",
        row=FIRST_BAD_WINDOW,
    )
    assert "encoder" in match.group(0)
    assert_nothing_half_written(run, never_started=["hallucinate"])


# --- bad Zarr metadata and tables in a dataset ------------------------------------------------------


def unknown_codec(folder: Path, array: str) -> None:
    """Replace the compressor inside ``array``'s sharding codec with a codec no zarr knows."""
    meta = array_meta(folder, array)
    meta["codecs"][0]["configuration"]["codecs"][1] = {"name": "no-such-codec", "configuration": {}}
    write_array_meta(folder, array, meta)


def test_loader_refuses_an_unknown_codec_naming_the_array(dataset):
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    unknown_codec(dataset, "cmd")
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="all")[0]
    assert_error_names(raised.value, file="dataset.zarr")
    assert "cmd" in f"{raised.value.file} {raised.value.field}", raised.value


def test_verify_names_the_array_whose_codec_is_unknown(dataset):
    """Guard (passes today)."""
    from lfhcp_data.dataset.verify import verify_dataset

    unknown_codec(dataset, "cmd")
    report = verify_dataset(str(dataset))
    assert any("dataset.zarr/cmd" in p.file for p in report.problems), [
        (p.file, p.problem) for p in report.problems
    ]


def test_coverage_command_refuses_an_unknown_codec_in_one_error_line(dataset):
    """Today ``coverage DATASET`` prints a full traceback."""
    unknown_codec(dataset, "pose")
    match = assert_refused(invoke("coverage", str(dataset), "--workers", "1"), file=str(dataset))
    assert "pose" in match.group(0)


def test_loader_refuses_a_dtype_other_than_format_v1s_naming_the_array(dataset):
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    meta = array_meta(dataset, "cmd")
    meta["data_type"] = "float64"
    write_array_meta(dataset, "cmd", meta)
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="all")[0]
    assert_error_names(raised.value, file="dataset.zarr")
    assert "cmd" in f"{raised.value.file} {raised.value.field}", raised.value


@pytest.fixture
def longer_samples(dataset: Path) -> Path:
    """``samples.parquet`` with 8 rows more (sequences 48..55 of a window 12) than the arrays have."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(dataset / "samples.parquet")
    extra = table.slice(40, 8).to_pydict()
    extra["sequence_id"] = list(range(48, 56))
    extra["window_id"] = [12] * 8
    replace_samples(dataset, pa.concat_tables([table, pa.Table.from_pydict(extra, schema=table.schema)]))
    return dataset


def test_loader_refuses_more_samples_than_array_rows(longer_samples):
    """Today the loader indexes past the arrays: a zarr bounds error naming no file."""
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    with pytest.raises(LfhcpError) as raised:
        loader = LfHCPDataset(longer_samples, split="all")
        loader[len(loader) - 1]
    assert_error_names(raised.value, file="samples.parquet")


def test_coverage_command_refuses_more_samples_than_array_rows_in_one_error_line(longer_samples):
    """Guard (passes today: an error naming the arrays' shapes and samples.parquet)."""
    match = assert_refused(
        invoke("coverage", str(longer_samples), "--workers", "1"), file=str(longer_samples)
    )
    assert "samples.parquet" in match.group(0)


def test_verify_reports_more_samples_than_array_rows(longer_samples):
    """Guard (passes today)."""
    from lfhcp_data.dataset.verify import verify_dataset

    assert any(
        p.file == "samples.parquet" and "56 rows" in p.problem
        for p in verify_dataset(str(longer_samples)).problems
    )
