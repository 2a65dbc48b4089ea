"""The artefact store: states, atomic commits, markers written last, and the run lock."""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from datetime import UTC, datetime

import pytest

from lfhcp_data.errors import StageError
from lfhcp_data.layout import BUILDING, COMPLETE, MANIFEST
from lfhcp_data.store import atomic
from lfhcp_data.store.artefact import StageState
from lfhcp_data.store.hashing import canonical_json, fingerprint, sha256_file, sha256_tree
from lfhcp_data.store.lock import RunLock
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir
from tests.factories import NO_CODE

FP_A, FP_B = "a" * 64, "b" * 64


def manifest_for(run: RunDir, stage: str, fp: str) -> StageManifest:
    return StageManifest(
        stage=stage,
        code=NO_CODE,
        fingerprint=fp,
        config={},
        inputs={},
        outputs=run.list_outputs(stage),
        wall_time_s=0.0,
        package_version="test",
        created_at=datetime.now(UTC),
    )


def test_fingerprint_depends_on_every_part_and_not_on_key_order():
    base = fingerprint("window", "1", {"a": 1, "b": 2}, {"ingest": FP_A})
    assert base == fingerprint("window", "1", {"b": 2, "a": 1}, {"ingest": FP_A})
    assert base != fingerprint("window", "2", {"a": 1, "b": 2}, {"ingest": FP_A})
    assert base != fingerprint("window", "1", {"a": 1, "b": 3}, {"ingest": FP_A})
    assert base != fingerprint("window", "1", {"a": 1, "b": 2}, {"ingest": FP_B})
    assert base != fingerprint("ingest", "1", {"a": 1, "b": 2}, {"ingest": FP_A})
    assert canonical_json({"b": 1, "a": [1, 2]}) == '{"a":[1,2],"b":1}'


def test_sha256_of_file_and_tree(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x").write_bytes(b"abc")
    assert (
        sha256_file(tmp_path / "d" / "x")
        == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    )
    before = sha256_tree(tmp_path / "d")
    (tmp_path / "d" / "y").write_bytes(b"")
    assert sha256_tree(tmp_path / "d") != before


def test_stage_lifecycle_missing_partial_complete_stale(tmp_path):
    run = RunDir(tmp_path / "run")
    assert run.state("s", FP_A) is StageState.MISSING
    out = run.begin("s", FP_A)
    (out / "data.bin").write_bytes(b"123")
    assert run.state("s", FP_A) is StageState.PARTIAL
    assert run.manifest("s") is None
    run.commit(manifest_for(run, "s", FP_A))
    assert run.state("s", FP_A) is StageState.COMPLETE
    assert run.state("s", FP_B) is StageState.STALE
    assert not (out / BUILDING).exists()
    assert [o.path for o in run.manifest("s").outputs] == ["data.bin"]
    assert (out / COMPLETE).read_text().strip() == FP_A


def test_begin_keeps_partial_work_of_the_same_fingerprint_and_drops_other(tmp_path):
    run = RunDir(tmp_path)
    out = run.begin("s", FP_A)
    (out / "shard-0").write_bytes(b"done")
    (out / ".tmp-123-shard-1").write_bytes(b"half")
    run.begin("s", FP_A)  # resume: finished work stays, temporaries go
    assert (out / "shard-0").exists() and not (out / ".tmp-123-shard-1").exists()
    run.begin("s", FP_B)  # another fingerprint: start clean
    assert not (out / "shard-0").exists()
    assert (out / BUILDING).read_text().strip() == FP_B


def test_rebuilding_a_complete_stage_removes_its_marker_first(tmp_path):
    run = RunDir(tmp_path)
    run.begin("s", FP_A)
    run.commit(manifest_for(run, "s", FP_A))
    run.begin("s", FP_B)
    assert run.manifest("s") is None
    assert run.state("s", FP_B) is StageState.PARTIAL


def test_a_marker_that_disagrees_with_the_manifest_is_not_complete(tmp_path):
    run = RunDir(tmp_path)
    run.begin("s", FP_A)
    run.commit(manifest_for(run, "s", FP_A))
    (tmp_path / "s" / COMPLETE).write_text(FP_B)
    assert run.manifest("s") is None
    assert (tmp_path / "s" / MANIFEST).exists()


def test_staged_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic.staged_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with atomic.staged_path(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole" and list(tmp_path.iterdir()) == [target]


def _hold_lock(root: str, ready, release) -> None:
    with RunLock(root):
        ready.set()
        release.wait(10)


def test_second_process_on_a_run_fails_clearly_or_waits(tmp_path):
    ctx = mp.get_context("spawn")
    ready, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold_lock, args=(str(tmp_path), ready, release))
    holder.start()
    try:
        assert ready.wait(20)
        with pytest.raises(StageError, match=f"in use by process {holder.pid}"), RunLock(tmp_path):
            pass
        start = time.monotonic()
        with pytest.raises(StageError), RunLock(tmp_path, wait_s=0.5):
            pass
        assert time.monotonic() - start >= 0.5
    finally:
        release.set()
        holder.join(10)
    with RunLock(tmp_path):  # free again once the holder is gone
        assert (tmp_path / ".lock").read_text() == str(os.getpid())


def test_input_errors_survive_a_process_boundary():
    import pickle

    from lfhcp_data.errors import InputError

    err = pickle.loads(pickle.dumps(InputError("a.csv", "t", "goes back", "sort it", row=4)))
    assert (err.file, err.field, err.row, str(err)) == (
        "a.csv",
        "t",
        4,
        "a.csv: t row 4: goes back. Fix: sort it",
    )


def test_a_relative_run_folder_is_made_absolute_for_tasks_on_other_machines(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    store = RunDir("runs/mine")
    assert store.root == tmp_path / "runs" / "mine" and store.stage_dir("render").is_absolute()


def test_scratch_is_kept_for_the_same_fingerprint_never_listed_and_dropped_at_commit(tmp_path):
    from lfhcp_data.layout import SCRATCH

    run = RunDir(tmp_path / "run")
    out = run.begin("s", FP_A)
    (out / SCRATCH).mkdir()
    (out / SCRATCH / "part-0").write_bytes(b"half done")
    (out / "data.bin").write_bytes(b"123")
    out = run.begin("s", FP_A)  # resumed: the work in progress is still there
    assert (out / SCRATCH / "part-0").read_bytes() == b"half done"
    manifest = manifest_for(run, "s", FP_A)
    assert [o.path for o in manifest.outputs] == ["data.bin"]
    run.commit(manifest)
    assert not (out / SCRATCH).exists() and run.state("s", FP_A) is StageState.COMPLETE
