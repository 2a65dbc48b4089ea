"""Exports stream: their peak memory does not grow with the dataset (measured as the child process's peak RSS)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lfhcp_data.testing.synthetic_dataset import SyntheticSpec
from tests.export.conftest import publish

REPO = Path(__file__).resolve().parents[2]
CHILD = textwrap.dedent("""
    import resource, sys
    from lfhcp_data.export import HfOptions, LeRobotOptions, export_dataset
    options = {"lerobot": LeRobotOptions(data_files_size_in_mb=2), "hf": HfOptions(row_group_mb=2)}[sys.argv[2]]
    export_dataset(sys.argv[1], sys.argv[2], sys.argv[3], options=options)
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # KiB on Linux
""")
#: Growth allowed from 256 to 1024 sequences: holding the larger dataset's scans in float32 alone would add ~100 MiB.
ALLOWED_GROWTH_MIB = 30


def peak_rss_mib(url: str, fmt: str, dest: Path) -> float:
    done = subprocess.run(
        [sys.executable, "-c", CHILD, url, fmt, str(dest)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return int(done.stdout.split()[-1]) / 1024


@pytest.mark.integration
@pytest.mark.parametrize("fmt", ["lerobot", "hf"])
def test_peak_memory_does_not_grow_with_the_dataset(fmt: str, tmp_path: Path):
    sizes = {}
    for windows in (64, 256):  # 256 and 1,024 obstacle-free sequences, 32 and 128 Zarr chunks
        url = publish(
            tmp_path / f"w{windows}",
            SyntheticSpec(windows=windows, samples_per_window=4, recordings=2, stride=60, open_space_every=1),
        )
        sizes[windows] = peak_rss_mib(url, fmt, tmp_path / f"w{windows}-out")
    assert sizes[256] - sizes[64] < ALLOWED_GROWTH_MIB, sizes
