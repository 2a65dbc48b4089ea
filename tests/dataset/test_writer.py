"""The writer: metadata, validation, kill-safe shards, byte-identical output in any order, last-written tables."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr

from lfhcp_data.dataset.files import folder_rows
from lfhcp_data.dataset.format import ARRAYS, DEFAULT_K_SLOTS, FORMAT_VERSION
from lfhcp_data.dataset.writer import (
    create_dataset,
    missing_shards,
    write_file_manifest,
    write_samples,
    write_shard,
)
from lfhcp_data.errors import InputError, LfhcpError
from lfhcp_data.testing.synthetic_dataset import (
    SyntheticSpec,
    synthetic_arrays,
    synthetic_samples,
    write_synthetic,
)

SPEC = SyntheticSpec(windows=10, samples_per_window=4)  # 40 sequences
CHUNK, SHARD = 4, 16  # shards 0, 1 of 16 and shard 2 of 8 sequences


def new_dataset(folder: Path) -> Path:
    path = folder / "dataset.zarr"
    create_dataset(path, SPEC.n_sequences, SPEC.k_slots, CHUNK, SHARD)
    return path


def shard_arrays(index: int) -> dict[str, np.ndarray]:
    start = index * SHARD
    return synthetic_arrays(SPEC, start, min(SPEC.n_sequences, start + SHARD))


def digests(path: Path) -> dict[str, str]:
    return {r.path: r.sha256 for r in folder_rows(path)}


def test_create_dataset_makes_metadata_only_with_the_format_layout(tmp_path):
    path = new_dataset(tmp_path)
    group = zarr.open_group(str(path), mode="r")
    assert group.attrs["format"] == FORMAT_VERSION and group.attrs["k_slots"] == DEFAULT_K_SLOTS
    for spec in ARRAYS:
        array = group[spec.name]
        assert array.shape == spec.shape(40, DEFAULT_K_SLOTS) and str(array.dtype) == spec.dtype
        assert array.chunks[0] == CHUNK and array.shards[0] == SHARD
    assert sorted(p.name for p in path.rglob("*") if p.is_file()) == ["zarr.json"] * (len(ARRAYS) + 1)
    assert missing_shards(path) == [0, 1, 2]


def test_create_dataset_keeps_finished_shards_of_the_same_layout_and_replaces_another(tmp_path):
    path = new_dataset(tmp_path)
    write_shard(path, 1, shard_arrays(1))
    new_dataset(tmp_path)  # a resumed run
    assert missing_shards(path) == [0, 2]
    create_dataset(path, 40, SPEC.k_slots, CHUNK, 8)  # another layout: starts over
    assert missing_shards(path) == list(range(5))


@pytest.mark.parametrize("chunk, shard", [(0, 16), (4, 10), (8, 4)])
def test_create_dataset_refuses_a_shard_that_is_not_whole_chunks(tmp_path, chunk, shard):
    with pytest.raises(InputError, match="rows_per_shard"):
        create_dataset(tmp_path / "d.zarr", 40, 27, chunk, shard)


def test_write_shard_then_read_back_every_array(tmp_path):
    path = new_dataset(tmp_path)
    for i in (2, 0, 1):
        write_shard(path, i, shard_arrays(i))
    assert missing_shards(path) == []
    group, expected = zarr.open_group(str(path), mode="r"), synthetic_arrays(SPEC, 0, 40)
    for spec in ARRAYS:
        np.testing.assert_array_equal(group[spec.name][:], expected[spec.name])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda a: a.pop("pose"), "missing \\['pose'\\]"),
        (lambda a: a.update(scans=a["scans"][:-1]), "scans: shape"),
        (lambda a: a.update(obstacle_kind=a["obstacle_kind"].astype(np.float64)), "obstacle_kind: dtype"),
        (lambda a: a["scans"].__setitem__((3, 0, 0), 5001), "scans row 3: range above"),
        (lambda a: a["obstacle_kind"].__setitem__((2, 0), 7), "obstacle_kind row 2"),
        (lambda a: a["obstacles"].__setitem__((1, 0, 5, 0), np.nan), "obstacles row 1"),
        (lambda a: a["obstacles"].__setitem__((0, 26, 5, 0), 1.0), "obstacles row 0"),
    ],
)
def test_write_shard_names_the_bad_array_and_row(tmp_path, change, match):
    path = new_dataset(tmp_path)
    arrays = shard_arrays(0)
    arrays["obstacle_kind"] = arrays["obstacle_kind"].copy()
    arrays["obstacle_kind"][:, 26] = 0  # slot 26 empty in every sequence of the shard
    arrays["obstacles"][:, 26] = np.nan
    change(arrays)
    with pytest.raises(InputError, match=match):
        write_shard(path, 0, arrays)
    assert missing_shards(path) == [0, 1, 2]


def test_write_shard_refuses_an_index_outside_the_dataset(tmp_path):
    with pytest.raises(InputError, match="shard_index"):
        write_shard(new_dataset(tmp_path), 3, shard_arrays(0))


def _crash_in_write(path: Path, index: int, after_renames: int | None) -> None:
    """Child process: write a shard and SIGKILL itself once ``after_renames`` shard files are in the
    store (None: while the first shard file's bytes are being flushed to its temporary)."""
    real, done = os.replace, [0]

    def replace(src, dst):
        into_store = Path(dst).is_relative_to(path)
        if after_renames is not None and into_store and done[0] == after_renames:
            os.kill(os.getpid(), signal.SIGKILL)
        real(src, dst)
        done[0] += into_store

    def fsync(fd):
        os.kill(os.getpid(), signal.SIGKILL)

    os.replace = replace  # only in this forked child
    if after_renames is None:
        os.fsync = fsync
    write_shard(path, index, shard_arrays(index))


@pytest.mark.parametrize(
    "after_renames", [None, 0, 3], ids=["while-writing", "before-renames", "between-renames"]
)
def test_kill_minus_9_mid_shard_leaves_no_partial_shard_and_resume_gives_the_same_bytes(
    tmp_path, after_renames
):
    clean = new_dataset(tmp_path / "clean")
    for i in range(3):
        write_shard(clean, i, shard_arrays(i))
    path = new_dataset(tmp_path / "crashed")
    write_shard(path, 0, shard_arrays(0))
    child = mp.get_context("fork").Process(target=_crash_in_write, args=(path, 1, after_renames))
    child.start()
    child.join(30)
    assert child.exitcode == -signal.SIGKILL
    assert missing_shards(path) == [1, 2]
    # Every file visible in the store is whole: equal to the clean run's file of the same name.
    crashed, reference = digests(path), digests(clean)
    assert len(crashed) == len(ARRAYS) + 1 + len(ARRAYS) + (after_renames or 0)
    assert all(reference[name] == sha for name, sha in crashed.items())
    assert not [p for p in path.rglob("*") if p.name.endswith(".partial") or p.name.startswith(".tmp-")]
    for i in missing_shards(path):  # the resumed run
        write_shard(path, i, shard_arrays(i))
    assert digests(path) == reference


def _write_one(args: tuple[Path, int]) -> None:
    path, index = args
    write_shard(path, index, shard_arrays(index))


def test_shard_bytes_do_not_depend_on_order_or_worker_count(tmp_path):
    forward = new_dataset(tmp_path / "forward")
    for i in range(3):
        write_shard(forward, i, shard_arrays(i))
    backward = new_dataset(tmp_path / "backward")
    for i in (2, 1, 0):
        write_shard(backward, i, shard_arrays(i))
    pooled = new_dataset(tmp_path / "pooled")
    with ProcessPoolExecutor(2, mp_context=mp.get_context("fork")) as pool:
        list(pool.map(_write_one, [(pooled, i) for i in (1, 2, 0)]))
    assert digests(forward) == digests(backward) == digests(pooled)
    assert len(digests(forward)) == 1 + len(ARRAYS) * 4


def test_write_samples_checks_the_table(tmp_path):
    new_dataset(tmp_path)
    table = synthetic_samples(SPEC)
    write_samples(tmp_path / "samples.parquet", table)
    assert pq.read_table(tmp_path / "samples.parquet").equals(table)
    with pytest.raises(InputError, match="missing \\['seed'\\]"):
        write_samples(tmp_path / "samples.parquet", table.drop(["seed"]))
    with pytest.raises(InputError, match="sequence_id"):
        write_samples(
            tmp_path / "samples.parquet", table.set_column(0, "sequence_id", pa.array(np.arange(40)[::-1]))
        )
    with pytest.raises(InputError, match="rows"):
        write_samples(tmp_path / "samples.parquet", table.slice(0, 39))


def test_write_file_manifest_lists_every_file_sorted_and_refuses_an_incomplete_dataset(tmp_path):
    path = new_dataset(tmp_path)
    write_shard(path, 0, shard_arrays(0))
    write_samples(tmp_path / "samples.parquet", synthetic_samples(SPEC))
    with pytest.raises(LfhcpError, match="shards \\[1, 2\\] are missing"):
        write_file_manifest(tmp_path)
    for i in (1, 2):
        write_shard(path, i, shard_arrays(i))
    (tmp_path / "manifest.json").write_text("{}")  # the stage manifest is not listed
    table = write_file_manifest(tmp_path)
    paths = table.column("path").to_pylist()
    assert paths == sorted(paths) and "samples.parquet" in paths and "manifest.json" not in paths
    assert len([p for p in paths if p.startswith("dataset.zarr/")]) == 1 + len(ARRAYS) * 4
    assert pq.read_table(tmp_path / "manifest.parquet").equals(table)


def test_write_synthetic_twice_gives_identical_manifests(tmp_path):
    write_synthetic(tmp_path / "a", SPEC, CHUNK, SHARD)
    write_synthetic(tmp_path / "b", SPEC, CHUNK, SHARD)
    assert (tmp_path / "a" / "manifest.parquet").read_bytes() == (
        tmp_path / "b" / "manifest.parquet"
    ).read_bytes()
