"""Issue 13, case 3: a corrupted chunk fails when it is read (a per-chunk checksum), not only in verify.

A flipped bit inside one chunk of a shard is found by ``verify`` (sha256 of the file) but the
loader and coverage decode it and serve wrong numbers. The flip chosen is one today's codec chain
decodes without complaint into other values; with a checksum in the chain no such flip exists and
the middle of the chunk is flipped instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import zarr
from zarr.storage import LocalStore

from tests.faults.support import array_meta, assert_refused, invoke, shard_file, shard_index

SILENT_TRIES = 400  # byte positions tried for a flip that decodes silently


def read_rows(folder: Path, array: str, a: int, b: int) -> np.ndarray:
    """Rows [a, b) of an array, read with zarr directly (no lfhcp_data check in the way)."""
    return zarr.open_array(store=LocalStore(str(folder / "dataset.zarr" / array), read_only=True), mode="r")[
        a:b
    ]


def flip_inside_chunk(folder: Path, array: str, shard: int, chunk_in_shard: int) -> int:
    """Flip one bit inside one chunk's bytes of a shard file; returns the byte offset flipped.

    Prefers an offset whose flip zarr decodes without error into values that differ (the silent
    corruption of the issue); falls back to the chunk's middle byte when every flip is caught.
    """
    meta = array_meta(folder, array)
    outer = meta["chunk_grid"]["configuration"]["chunk_shape"][0]
    inner = meta["codecs"][0]["configuration"]["chunk_shape"][0]
    path = shard_file(folder, array, shard)
    blob = bytearray(path.read_bytes())
    offset, nbytes = shard_index(bytes(blob), outer // inner)[chunk_in_shard]
    a = shard * outer + chunk_in_shard * inner
    truth = read_rows(folder, array, a, a + inner)
    for position in range(offset + nbytes - 1, max(offset, offset + nbytes - 1 - SILENT_TRIES), -1):
        blob[position] ^= 0x10
        path.write_bytes(blob)
        try:
            silent = not np.array_equal(read_rows(folder, array, a, a + inner), truth, equal_nan=True)
        except Exception:
            silent = False
        if silent:
            return position
        blob[position] ^= 0x10
    middle = offset + nbytes // 2
    blob[middle] ^= 0x10
    path.write_bytes(blob)
    return middle


def test_loader_fails_on_a_flipped_bit_in_a_cmd_chunk(dataset):
    """Today the loader serves the changed actions of the corrupted chunk (sequences 24..31) as data."""
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.loader import LfHCPDataset

    clean = LfHCPDataset(dataset, split="all")[24 * 38 + 5]
    flip_inside_chunk(dataset, "cmd", shard=1, chunk_in_shard=1)
    with pytest.raises(LfhcpError) as raised:
        served = LfHCPDataset(dataset, split="all")[24 * 38 + 5]
        changed = not all(
            np.array_equal(served[k].numpy(), clean[k].numpy()) for k in ("past_actions", "future_actions")
        )
        pytest.fail(
            f"the loader served the corrupted chunk without an error ({'changed values' if changed else 'values unchanged'})"
        )
    assert "cmd" in str(raised.value), f"the error does not name the array: {raised.value}"


def test_loader_still_serves_intact_chunks_beside_a_corrupted_one(dataset):
    """Guard (passes today): the check is per chunk, so the other chunks of the dataset stay readable."""
    from lfhcp_data.loader import LfHCPDataset

    clean = LfHCPDataset(dataset, split="all")[2 * 38]
    flip_inside_chunk(dataset, "cmd", shard=1, chunk_in_shard=1)
    served = LfHCPDataset(dataset, split="all")[2 * 38]
    assert all(np.array_equal(served[k].numpy(), clean[k].numpy()) for k in clean)


def test_coverage_fails_on_a_flipped_bit_in_an_obstacles_chunk(dataset):
    """Today coverage bins the corrupted obstacle positions as if they were data."""
    from lfhcp_data.config.coverage import CoverageConfig
    from lfhcp_data.errors import LfhcpError
    from lfhcp_data.stages.coverage.stream import dataset_coverage

    flip_inside_chunk(dataset, "obstacles", shard=0, chunk_in_shard=0)
    with pytest.raises(LfhcpError) as raised:
        dataset_coverage(str(dataset), CoverageConfig())
    assert "obstacles" in str(raised.value), f"the error does not name the array: {raised.value}"


def test_coverage_command_names_the_corrupted_array_in_one_error_line(dataset):
    flip_inside_chunk(dataset, "obstacle_velocity", shard=2, chunk_in_shard=1)
    outcome = invoke("coverage", str(dataset), "--workers", "1")
    match = assert_refused(outcome, file=str(dataset))
    assert "obstacle_velocity" in match.group(0)
