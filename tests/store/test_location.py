"""The run store behind an fsspec URL: paths, atomic writes, staging, temporaries, RunDir and RunLock on memory://."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from uuid import uuid4

import fsspec.config
import numpy as np
import pytest
from upath import UPath

from lfhcp_data.errors import StageError
from lfhcp_data.layout import BUILDING, COMPLETE, KIND, LOCK, MANIFEST, TMP_PREFIX
from lfhcp_data.store import arrays, atomic, hashing
from lfhcp_data.store.artefact import StageState
from lfhcp_data.store.location import (
    is_remote,
    list_files,
    make_dirs,
    store_path,
)
from lfhcp_data.store.lock import RunLock
from lfhcp_data.store.manifest import OutputFile, StageManifest
from lfhcp_data.store.run import RunDir
from tests.factories import NO_CODE

FP_A, FP_B = "a" * 64, "b" * 64


@pytest.fixture
def mem() -> Iterator[UPath]:
    """A fresh prefix in fsspec's in-process memory filesystem, removed afterwards."""
    root = store_path(f"memory://lfhcp-test-{uuid4().hex}")
    assert is_remote(root)
    yield root
    if root.fs.exists(root.path):
        root.fs.rm(root.path, recursive=True)
    assert not list_files(root)


def manifest_for(run: RunDir, stage: str, fp: str, outputs: list[OutputFile] | None = None) -> StageManifest:
    return StageManifest(
        stage=stage,
        code=NO_CODE,
        fingerprint=fp,
        config={},
        inputs={},
        outputs=run.list_outputs(stage) if outputs is None else outputs,
        wall_time_s=0.0,
        package_version="test",
        created_at=datetime.now(UTC),
    )


# --- store_path ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("where", "expected"),
    [("/x", Path("/x")), ("rel/x", Path("rel/x")), ("file:///x", Path("/x")), (Path("/y/z"), Path("/y/z"))],
)
def test_local_paths_and_file_urls_are_plain_paths(where, expected):
    path = store_path(where)
    assert type(path) is type(Path()) and path == expected
    assert not is_remote(path)


@pytest.mark.parametrize(
    "where", [UPath("file:///x/y"), UPath("local:///x/y"), UPath("/x/y"), "local:///x/y"]
)
def test_a_local_upath_or_local_url_is_a_plain_path(where):
    path = store_path(where)
    assert type(path) is type(Path()) and path == Path("/x/y")
    assert not is_remote(path)


@pytest.fixture
def fsspec_conf(monkeypatch):
    """fsspec's global configuration and FSSPEC_* variables, restored after the test."""
    monkeypatch.setattr(fsspec.config, "conf", {k: dict(v) for k, v in fsspec.config.conf.items()})
    for key in [k for k in os.environ if k.startswith("FSSPEC_")]:
        monkeypatch.delenv(key)
    monkeypatch.setenv("FSSPEC_MEMORY", "{}")  # restored (removed) after the test
    return fsspec.config.conf


def test_storage_options_go_to_fsspec_configuration_never_into_the_path(fsspec_conf):
    name = f"lfhcp-test-{uuid4().hex}"
    path = store_path(f"memory://{name}/run", {"secret": "s3cr3t-value", "colour": "blue"})
    assert isinstance(path, UPath) and is_remote(path) and not isinstance(path, Path)
    assert path.protocol == "memory" and str(path) == f"memory://{name}/run"
    assert dict(path.storage_options) == {}
    assert b"s3cr3t-value" not in pickle.dumps(path) and b"s3cr3t-value" not in pickle.dumps(
        path / "sample" / "x.parquet"
    )
    assert fsspec_conf["memory"] == {"secret": "s3cr3t-value", "colour": "blue"}
    assert json.loads(os.environ["FSSPEC_MEMORY"]) == {
        "secret": "s3cr3t-value",
        "colour": "blue",
    }  # what spawned workers read
    store_path(f"memory://{name}/other", {"colour": "red"})
    assert fsspec_conf["memory"] == {"secret": "s3cr3t-value", "colour": "red"}  # merged, the new value wins
    assert store_path(path) is path  # already a URL path: kept as it is


def test_a_child_process_reads_the_configured_options(fsspec_conf, tmp_path):
    store_path("memory://lfhcp-child/run", {"colour": "green"})
    out = subprocess.run(
        [sys.executable, "-c", "import fsspec.config; print(fsspec.config.conf['memory']['colour'])"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "green"


def test_tmp_sibling_names_host_and_process(tmp_path):
    tmp = atomic.tmp_sibling(tmp_path / "out.parquet")
    assert tmp.parent == tmp_path and tmp.name.startswith(TMP_PREFIX) and tmp.name.endswith("-out.parquet")
    assert f"-{os.getpid()}-" in tmp.name and os.uname().nodename in tmp.name


# --- atomic writes, remove, list_files ---------------------------------------------------------


def test_write_bytes_remove_and_list_files_round_trip_on_memory(mem):
    assert list_files(mem) == {} and list_files(mem / "absent") == {}
    make_dirs(mem / "a")  # a no-op on an object store: folders are key prefixes
    atomic.write_bytes(mem / "a" / "one.bin", b"12345")
    atomic.write_text(mem / "a" / "b" / "two.txt", "héllo")
    atomic.write_bytes(mem / "top", b"")
    assert list_files(mem) == {"a/one.bin": 5, "a/b/two.txt": len("héllo".encode()), "top": 0}
    assert list_files(mem / "a") == {"one.bin": 5, "b/two.txt": 6}
    assert (mem / "a" / "one.bin").read_bytes() == b"12345"
    assert (mem / "a" / "b" / "two.txt").read_text() == "héllo"
    atomic.write_bytes(mem / "a" / "one.bin", b"xy")  # replaced whole, no temporary left
    assert list_files(mem) == {"a/one.bin": 2, "a/b/two.txt": 6, "top": 0}

    atomic.remove(mem / "a" / "b")  # a folder, recursively
    assert list_files(mem) == {"a/one.bin": 2, "top": 0}
    atomic.remove(mem / "top")
    atomic.remove(mem / "never-written")  # absent: nothing to do
    assert list_files(mem) == {"a/one.bin": 2}


def test_write_bytes_through_a_scratch_elsewhere_leaves_no_temporary_even_when_the_rename_fails(
    tmp_path, monkeypatch
):
    target = tmp_path / "g.zarr" / "x" / "c" / "0"
    scratch = atomic.tmp_sibling(target, within=tmp_path)
    assert (
        scratch.parent == tmp_path
        and scratch.name.endswith("-g.zarr_x_c_0")
        and scratch.name.startswith(TMP_PREFIX)
    )
    atomic.write_bytes(target, b"whole", scratch=scratch)
    assert target.read_bytes() == b"whole" and list_files(tmp_path) == {"g.zarr/x/c/0": 5}

    def failing_replace(src, dst):
        assert Path(src) == scratch and Path(src).read_bytes() == b"other"  # the bytes went to the scratch
        raise OSError("disk gone")

    monkeypatch.setattr(atomic.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk gone"):
        atomic.write_bytes(target, b"other", scratch=scratch)
    assert target.read_bytes() == b"whole" and list_files(tmp_path) == {"g.zarr/x/c/0": 5}


# --- staged_path ---------------------------------------------------------------------------------


def test_staged_path_uploads_a_file_on_success(mem):
    target = mem / "out" / "t.txt"
    with atomic.staged_path(target) as tmp:
        assert isinstance(tmp, Path) and not is_remote(tmp) and tmp.name == "t.txt"
        tmp.write_text("whole")
        assert list_files(mem) == {}  # nothing at the URL until the block ends
    assert not tmp.exists() and not tmp.parent.exists()  # the local scratch is gone
    assert list_files(mem) == {"out/t.txt": 5} and target.read_text() == "whole"
    with atomic.staged_path(target) as tmp:  # replaces an existing file
        tmp.write_text("again!")
    assert target.read_text() == "again!"


def test_staged_path_uploads_a_zarr_group_built_locally(mem):
    target = mem / "stage" / "data.zarr"
    values = np.arange(60, dtype=np.float32).reshape(20, 3)
    with atomic.staged_path(target) as tmp:
        group = arrays.open_new_group(tmp, attributes={"kind": "test"})
        arrays.create_array(group, "x", values.shape, values.dtype, chunk_rows=8, zstd_level=3)[:] = values
        arrays.create_array(group, "ids", (20,), "int64", chunk_rows=5, zstd_level=0)[:] = np.arange(20)
        assert list_files(mem) == {}
    uploaded = list_files(target)
    assert "zarr.json" in uploaded and "x/zarr.json" in uploaded and len(uploaded) > 3
    assert not any(TMP_PREFIX in rel for rel in uploaded)
    back = arrays.open_group(target)
    assert dict(back.attrs) == {"kind": "test"}
    np.testing.assert_array_equal(back["x"][:], values)
    np.testing.assert_array_equal(back["ids"][:], np.arange(20))


def test_staged_path_replaces_a_folder_without_leaving_old_files(mem):
    target = mem / "group"
    atomic.write_bytes(target / "old-only", b"stale")
    with atomic.staged_path(target) as tmp:
        tmp.mkdir()
        (tmp / "new").write_bytes(b"fresh")
    assert list_files(target) == {"new": 5}


def test_staged_path_on_memory_leaves_nothing_when_the_block_fails(mem):
    target, folder = mem / "fail.txt", mem / "fail.zarr"
    with pytest.raises(RuntimeError, match="boom"), atomic.staged_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    with pytest.raises(RuntimeError, match="boom"), atomic.staged_path(folder) as tmp_dir:
        arrays.create_array(arrays.open_new_group(tmp_dir), "x", (4,), "int32", chunk_rows=2, zstd_level=0)[
            :
        ] = 1
        raise RuntimeError("boom")
    assert list_files(mem) == {}
    assert not tmp.exists() and not tmp_dir.exists()
    atomic.write_text(target, "kept")  # an existing target is untouched by a failed replacement
    with pytest.raises(RuntimeError), atomic.staged_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list_files(mem) == {"fail.txt": 4} and target.read_text() == "kept"


# --- clean_temporaries ---------------------------------------------------------------------------


LEFTOVERS = [
    f"{TMP_PREFIX}host-1-top.parquet",
    f"a/{TMP_PREFIX}host-2-mid.bin",
    f"a/b/c/{TMP_PREFIX}deep.json",
    f"a/{TMP_PREFIX}host-3-g.zarr/zarr.json",
    f"a/{TMP_PREFIX}host-3-g.zarr/x/c/0",
]
KEPT = ["keep.txt", "a/keep.bin", "a/b/c/keep.json", "a/not.tmp-file", "a/g.zarr/zarr.json", "a/g.zarr/x/c/0"]


def _populate(root, names):
    for rel in names:
        atomic.write_bytes(root / rel, rel.encode())


@pytest.mark.parametrize("where", ["local", "memory"])
def test_clean_temporaries_removes_top_level_leftovers_only(where, tmp_path, request):
    root = tmp_path / "stage" if where == "local" else request.getfixturevalue("mem") / "stage"
    _populate(root, LEFTOVERS + KEPT)
    atomic.clean_temporaries(root)
    assert set(list_files(root)) == set(LEFTOVERS[1:] + KEPT)  # writers put temporaries at the top level only
    atomic.clean_temporaries(root)  # idempotent
    assert set(list_files(root)) == set(LEFTOVERS[1:] + KEPT)
    atomic.clean_temporaries(root / "absent")  # absent folder: nothing to do


def test_clean_temporaries_removes_a_top_level_temporary_folder_on_disk(tmp_path):
    (tmp_path / f"{TMP_PREFIX}x-1-g.zarr" / "sub").mkdir(parents=True)
    (tmp_path / "kept").mkdir()
    atomic.clean_temporaries(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["kept"]


# --- RunDir on a URL -------------------------------------------------------------------------------


def test_run_dir_lifecycle_on_memory(mem):
    run = RunDir(str(mem / "run"))
    assert is_remote(run.root) and run.stage_dir("s") == mem / "run" / "s"
    assert run.state("s", FP_A) is StageState.MISSING
    out = run.begin("s", FP_A)
    assert (out / BUILDING).read_text().strip() == FP_A
    atomic.write_bytes(out / "data.bin", b"payload")
    atomic.write_bytes(out / "g.zarr" / "zarr.json", b"{}")
    atomic.write_bytes(out / f"{TMP_PREFIX}h-1-half.bin", b"half")  # a temporary is never an output
    assert run.state("s", FP_A) is StageState.PARTIAL and run.manifest("s") is None

    outputs = run.list_outputs("s")
    assert outputs == [
        OutputFile(path="data.bin", bytes=7, sha256=hashlib.sha256(b"payload").hexdigest()),
        OutputFile(path="g.zarr/zarr.json", bytes=2, sha256=hashlib.sha256(b"{}").hexdigest()),
    ]
    run.commit(manifest_for(run, "s", FP_A, outputs))
    assert run.state("s", FP_A) is StageState.COMPLETE and run.state("s", FP_B) is StageState.STALE
    manifest = run.manifest("s")
    assert manifest is not None and manifest.fingerprint == FP_A and manifest.outputs == outputs
    assert set(list_files(out)) == {
        "data.bin",
        "g.zarr/zarr.json",
        f"{TMP_PREFIX}h-1-half.bin",
        MANIFEST,
        COMPLETE,
        KIND,
    }
    assert (out / COMPLETE).read_text().strip() == FP_A

    # the same object from another RunDir on the URL (what a second command sees)
    assert RunDir(mem / "run").manifest("s") == manifest

    run.begin("s", FP_B)  # another fingerprint: the old outputs and marker go
    assert run.state("s", FP_B) is StageState.PARTIAL
    assert set(list_files(out)) == {BUILDING, KIND} and (out / KIND).read_text() == "s"


def test_begin_on_memory_resumes_the_same_fingerprint_and_drops_temporaries(mem):
    run = RunDir(mem)
    out = run.begin("s", FP_A)
    atomic.write_bytes(out / "shard-0", b"done")
    atomic.write_bytes(out / f"{TMP_PREFIX}h-9-shard-1", b"half")
    run.begin("s", FP_A)
    assert set(list_files(out)) == {BUILDING, KIND, "shard-0"}


def test_list_outputs_trusts_a_known_sha256_only_when_the_size_matches(mem, monkeypatch):
    run = RunDir(mem)
    out = run.begin("s", FP_A)
    atomic.write_bytes(out / "a.bin", b"aaaa")
    atomic.write_bytes(out / "b.bin", b"bbbbbb")
    real = hashlib.sha256(b"aaaa").hexdigest()
    fake = "f" * 64  # not the hash of anything written: if it shows up, the file was not read
    hashed: list[str] = []
    real_sha256_file = (
        hashing.sha256_file
    )  # what RunDir.list_outputs reads files with (through hashing.hash_files)
    monkeypatch.setattr(
        hashing,
        "sha256_file",
        lambda path, progress=None: hashed.append(path.name) or real_sha256_file(path, progress),
    )

    trusted = run.list_outputs("s", known={"a.bin": OutputFile(path="a.bin", bytes=4, sha256=fake)})
    assert trusted[0] == OutputFile(path="a.bin", bytes=4, sha256=fake)
    assert trusted[1] == OutputFile(path="b.bin", bytes=6, sha256=hashlib.sha256(b"bbbbbb").hexdigest())
    assert hashed == ["b.bin"]

    hashed.clear()
    wrong_size = run.list_outputs("s", known={"a.bin": OutputFile(path="a.bin", bytes=5, sha256=fake)})
    assert wrong_size[0] == OutputFile(path="a.bin", bytes=4, sha256=real)
    assert sorted(hashed) == ["a.bin", "b.bin"]


# --- RunLock on a URL ---------------------------------------------------------------------------


def test_run_lock_on_a_url_is_a_lease_object_that_excludes_a_second_holder(mem):
    url = str(mem / "run")
    with RunLock(url) as held:
        lease = json.loads((mem / "run" / LOCK).read_bytes())
        assert (lease["host"], lease["pid"]) == (socket.gethostname(), os.getpid()) and lease[
            "expires_at"
        ] > time.time()
        # another writer (here: another lease holder in this process) is refused, naming the holder
        with (
            pytest.raises(
                StageError,
                match=f"{url}: lock: run is in use by host {socket.gethostname()} process {os.getpid()}",
            ),
            RunLock(url),
        ):
            pass
        with RunLock(str(mem / "other")):  # another run is not blocked
            pass
        held.check()
    assert not (mem / "run" / LOCK).exists()  # released
    with RunLock(url):  # free again
        pass


def test_a_killed_writers_expired_lease_is_taken_over_and_a_live_one_is_renewed(mem):
    url = str(mem / "run")
    (mem / "run" / LOCK).write_bytes(
        json.dumps({"host": "elsewhere", "pid": 1, "token": "t", "expires_at": time.time() + 0.6}).encode()
    )
    with pytest.raises(StageError, match="run is in use by host elsewhere process 1"), RunLock(url):
        pass
    time.sleep(0.7)  # the killed writer's lease expires
    with RunLock(url, lease_s=0.6) as held:
        first = json.loads((mem / "run" / LOCK).read_bytes())
        assert first["host"] == socket.gethostname()
        time.sleep(0.5)  # a renewal (every lease_s / 3) moved the expiry on
        assert json.loads((mem / "run" / LOCK).read_bytes())["expires_at"] > first["expires_at"]
        # someone overwrites the lease: the holder notices and refuses to go on
        (mem / "run" / LOCK).write_bytes(
            json.dumps({"host": "thief", "pid": 2, "token": "x", "expires_at": time.time() + 60}).encode()
        )
        time.sleep(0.5)
        with pytest.raises(StageError, match="lost its lease"):
            held.check()
    assert json.loads((mem / "run" / LOCK).read_bytes())["host"] == "thief"  # never deleted another's lease
