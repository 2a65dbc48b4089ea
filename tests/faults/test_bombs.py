"""Issue 13, case 8: decompression bombs are refused before any chunk is decoded.

An array's ``zarr.json`` is rewritten to declare one chunk of 10,000,000 rows (no sharding, zstd),
and that chunk's file is a valid zstd frame of RLE blocks: about 115 KB that decode to 3.76 GB
(``goal``) or 2.7 GB (``obstacle_kind``, 100,000,000 rows). Today ``LfHCPDataset(...)[0]`` takes
3.98 GB. Every reader must compare each array's shape, dtype, chunk and shard shape with format v1
and ``dataset.json`` before decoding and refuse, naming the array; the probe's 1.5 GB heap limit
keeps today's failure off the machine (it ends in MemoryError), and the peak resident memory of
the refusal must stay far below the bomb.
"""

from __future__ import annotations

import json
import math
import resource
import shutil
from pathlib import Path

import numpy as np

from tests.faults.support import (
    array_meta,
    assert_probe_refused,
    assert_refused,
    edit_dataset_json,
    probe,
    run_cli,
    write_array_meta,
    zstd_bomb,
)

CLI_MEMORY_CAP = (
    3_000_000_000  # bytes of heap for the CLI (its thread arenas reserve ~1.5 GB it never touches)
)
PEAK_BOUND = 1_000_000_000  # bytes: an idle probe takes ~0.4 GB; every bomb here decodes to more than 2.7 GB
LOADER = {"LfHCPDataset": "lfhcp_data.loader"}
COVERAGE = {
    "dataset_coverage": "lfhcp_data.stages.coverage.stream",
    "CoverageConfig": "lfhcp_data.config.coverage",
}
VERIFY = {"verify_dataset": "lfhcp_data.dataset.verify"}


def plant_bomb(folder: Path, array: str, rows: int) -> int:
    """Declare ``array`` as one unsharded zstd chunk of ``rows`` rows and write that chunk as a bomb; returns its decoded bytes."""
    meta = array_meta(folder, array)
    trailing = meta["shape"][1:]
    meta["chunk_grid"]["configuration"]["chunk_shape"] = [rows, *trailing]
    meta["codecs"] = [
        {"name": "bytes", "configuration": {"endian": "little"}},
        {"name": "zstd", "configuration": {"level": 1, "checksum": False}},
    ]
    root = folder / "dataset.zarr" / array
    shutil.rmtree(root / "c")
    write_array_meta(folder, array, meta)
    decoded = rows * math.prod(trailing) * np.dtype(meta["data_type"]).itemsize
    chunk = root / "c" / Path(*["0"] * len(meta["shape"]))
    chunk.parent.mkdir(parents=True, exist_ok=True)
    chunk.write_bytes(zstd_bomb(decoded))
    return decoded


def invoke_bounded(*args: str):
    """The CLI in a child limited like a probe (a bomb decoded here would take the test process down)."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_DATA, (CLI_MEMORY_CAP, CLI_MEMORY_CAP))

    return run_cli(*args, timeout=120, preexec_fn=limit)


def dataset_json(folder: Path) -> dict:
    """The parsed dataset.json of a version folder."""
    return json.loads((folder / "dataset.json").read_text())


def assert_refused_in_bounds(result: dict, array: str, decoded: int) -> None:
    """The probe refused with an LfhcpError naming ``array``, its peak memory far below the bomb's ``decoded`` bytes."""
    assert_probe_refused(result, file=array)
    assert result["maxrss_bytes"] < min(PEAK_BOUND, decoded / 3), (
        f"peak memory {result['maxrss_bytes'] / 1e9:.2f} GB: the bomb was decoded"
    )


def test_bomb_file_is_small_and_decodes_to_its_declared_size():
    """The bomb is what the issue describes: a ~115 KB frame for 3.76 GB (checked on a small one)."""
    from numcodecs import Zstd

    assert len(zstd_bomb(10_000_000 * 47 * 2 * 4)) < 120_000
    small = zstd_bomb(300_000)
    assert Zstd().decode(small) == bytes(300_000)


def test_loader_refuses_a_bomb_before_decoding_it(dataset):
    """dataset.json still says chunks of 8 rows, the array's zarr.json says 10,000,000."""
    decoded = plant_bomb(dataset, "goal", 10_000_000)
    result = probe(f"LfHCPDataset({str(dataset)!r}, split='all')[0]", LOADER, trace_memory_errors=True)
    assert_refused_in_bounds(result, "goal", decoded)


def test_loader_refuses_a_bomb_that_dataset_json_agrees_with(dataset):
    """dataset.json edited to declare the same huge chunk: format v1's own bounds must still refuse it."""
    decoded = plant_bomb(dataset, "goal", 10_000_000)
    edit_dataset_json(
        dataset,
        arrays={
            "goal": {
                **dataset_json(dataset)["arrays"]["goal"],
                "chunks": [10_000_000, 47, 2],
                "shards": [10_000_000, 47, 2],
            }
        },
    )
    result = probe(f"LfHCPDataset({str(dataset)!r}, split='all')[0]", LOADER, trace_memory_errors=True)
    assert_refused_in_bounds(result, "goal", decoded)


def test_coverage_refuses_a_bomb_before_decoding_it(dataset):
    decoded = plant_bomb(dataset, "pose", 10_000_000)
    result = probe(
        f"dataset_coverage({str(dataset)!r}, CoverageConfig())", COVERAGE, trace_memory_errors=True
    )
    assert_refused_in_bounds(result, "pose", decoded)


def test_verify_reports_a_bomb_without_decoding_it(dataset):
    """verify names the metadata mismatch today, then decodes obstacle_kind anyway (2.7 GB) and
    reports the MemoryError it caught as "cannot be decoded"."""
    decoded = plant_bomb(dataset, "obstacle_kind", 100_000_000)
    result = probe(f"verify_dataset({str(dataset)!r})", VERIFY, trace_memory_errors=True)
    assert not result["timed_out"] and "error" not in result, result
    problems = [f"{file}: {problem}" for file, problem in result["problems"]]
    assert not result["ok"] and any("obstacle_kind" in text for text in problems), problems
    assert not result["memory_errors"], (
        f"verify tried to decode the bomb and ran out of memory (at {result['memory_errors'][:3]})"
    )
    assert result["maxrss_bytes"] < min(PEAK_BOUND, decoded / 3), (
        f"peak memory {result['maxrss_bytes'] / 1e9:.2f} GB: the bomb was decoded"
    )


def test_coverage_command_refuses_a_bomb_in_one_error_line(dataset):
    plant_bomb(dataset, "obstacle_radius", 100_000_000)
    match = assert_refused(invoke_bounded("coverage", str(dataset), "--workers", "1"), file=str(dataset))
    assert "obstacle_radius" in match.group(0)
