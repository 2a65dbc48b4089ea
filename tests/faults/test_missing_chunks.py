"""Issue 13, case 2: a missing chunk inside the declared shape is an error, never fill values.

The dataset has 48 sequences in chunks of 8 and shards of 16 (3 shards of 2 chunks per array).
Zarr reads an absent shard, or a chunk its shard's index lacks, as the fill value (5000 mm scans,
NaN commands): the loader, coverage and verify must refuse instead, naming the array and the
shard or chunk, and verify must find every missing chunk whatever the manifest says.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import zarr
from zarr.core.buffer import default_buffer_prototype
from zarr.storage import LocalStore, MemoryStore

from tests.faults.support import array_meta, assert_refused, invoke, reseal, shard_file

STEPS_PER_SEQUENCE = 38  # items of one sequence with history 5 and horizon 5 (47 - 5 - 5 + 1)


def first_item(sequence: int) -> int:
    """Index, in LfHCPDataset(split="all"), of the first item of ``sequence``."""
    return sequence * STEPS_PER_SEQUENCE


def names_the_place(text: str, array: str, shard: int, chunk: int) -> bool:
    """Whether an error names ``array`` and its shard (key ``c/<shard>/...`` or "shard N") or chunk ("chunk N")."""
    return array in text and bool(
        re.search(rf"c/{shard}/0|shard\D{{0,3}}{shard}\b|chunk\D{{0,3}}\(?{chunk}\b", text)
    )


def drop_chunk_from_shard(folder: Path, array: str, shard: int, chunk_in_shard: int) -> None:
    """Rewrite one shard file of ``array`` with the same data except that one of its chunks is absent from its index."""
    meta = array_meta(folder, array)
    outer = meta["chunk_grid"]["configuration"]["chunk_shape"][0]
    inner = meta["codecs"][0]["configuration"]["chunk_shape"][0]
    original = zarr.open_array(
        store=LocalStore(str(folder / "dataset.zarr" / array), read_only=True), mode="r"
    )
    buffers = {
        "zarr.json": default_buffer_prototype().buffer.from_bytes(
            (folder / "dataset.zarr" / array / "zarr.json").read_bytes()
        )
    }
    rebuilt = zarr.open_array(store=MemoryStore(buffers), mode="r+")
    for c in range(outer // inner):
        if c != chunk_in_shard:
            a = shard * outer + c * inner
            rebuilt[a : a + inner] = original[a : a + inner]
    key = shard_file(folder, array, shard).relative_to(folder / "dataset.zarr" / array).as_posix()
    shard_file(folder, array, shard).write_bytes(buffers[key].to_bytes())


@pytest.mark.parametrize(("array", "shard", "sequence"), [("scans", 1, 20), ("cmd", 0, 3), ("goal", 2, 40)])
def test_loader_refuses_a_missing_shard(dataset, array, shard, sequence):
    """LfHCPDataset serves 5.0 m scans and NaN actions from a deleted shard today."""
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    shard_file(dataset, array, shard).unlink()
    with pytest.raises(LfhcpError) as raised:
        LfHCPDataset(dataset, split="all")[first_item(sequence)]
    assert names_the_place(str(raised.value), array, shard, sequence // 8), (
        f"the error does not name {array} shard {shard}: {raised.value}"
    )


def test_loader_refuses_a_chunk_missing_from_its_shard(dataset):
    """Shard 0 of scans without its chunk 1 (sequences 8..15): today those read as 5000 mm, no error."""
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    drop_chunk_from_shard(dataset, "scans", shard=0, chunk_in_shard=1)
    loader = LfHCPDataset(dataset, split="all")
    assert loader[first_item(2)]["scans"].shape == (
        5,
        720,
    )  # chunk 0 of the shard is still there and readable
    with pytest.raises(LfhcpError) as raised:
        loader[first_item(10)]
    assert names_the_place(str(raised.value), "scans", 0, 1), (
        f"the error does not name scans chunk 1 / shard 0: {raised.value}"
    )


@pytest.mark.parametrize("quick", [False, True], ids=["full", "quick"])
def test_verify_reports_every_missing_shard_even_with_a_rebuilt_manifest(dataset, quick):
    """Delete two shards and rebuild manifest.parquet and dataset.json to match: verify says intact today."""
    from lfhcp_data.dataset.verify import verify_dataset

    for array, shard in (("scans", 1), ("goal", 2)):
        shard_file(dataset, array, shard).unlink()
    reseal(dataset)
    report = verify_dataset(str(dataset), quick=quick)
    assert not report.ok, "verify calls a dataset with two shards missing intact"
    found = [f"{p.file}: {p.problem}" for p in report.problems]
    for array, shard in (("scans", 1), ("goal", 2)):
        assert any(names_the_place(text, array, shard, 2 * shard) for text in found), (
            f"{array} shard {shard} not reported: {found}"
        )


def test_verify_reports_a_chunk_missing_from_its_shard_even_with_a_rebuilt_manifest(dataset):
    from lfhcp_data.dataset.verify import verify_dataset

    drop_chunk_from_shard(dataset, "cmd", shard=2, chunk_in_shard=0)
    reseal(dataset)
    report = verify_dataset(str(dataset))
    found = [f"{p.file}: {p.problem}" for p in report.problems]
    assert not report.ok and any(names_the_place(text, "cmd", 2, 4) for text in found), (
        f"the missing chunk is not reported: {found}"
    )


def test_coverage_refuses_a_missing_obstacles_shard(dataset):
    """dataset_coverage scores the NaN fill values of a deleted shard as 'no obstacle' today."""
    from lfhcp_data.config.coverage import CoverageConfig
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.stages.coverage.stream import dataset_coverage

    shard_file(dataset, "obstacles", 1).unlink()
    with pytest.raises(LfhcpError) as raised:
        dataset_coverage(str(dataset), CoverageConfig())
    assert names_the_place(str(raised.value), "obstacles", 1, 2), (
        f"the error does not name obstacles shard 1: {raised.value}"
    )


def test_coverage_command_refuses_a_missing_shard_in_one_error_line(dataset):
    shard_file(dataset, "obstacle_kind", 2).unlink()
    outcome = invoke("coverage", str(dataset), "--workers", "1")
    match = assert_refused(outcome, file=str(dataset))
    assert names_the_place(match.group(0), "obstacle_kind", 2, 4), match.group(0)
