"""Shared fixtures: the real recording (skipped with a message where ../shared is absent) and small runs."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_RECORDING = REPO.parent / "shared" / "data" / "jackal-odometry-1ms.p"


@pytest.fixture(scope="session")
def shared_recording() -> Path:
    """The real 50 Hz Jackal recording, or a skip saying where it was looked for."""
    if not SHARED_RECORDING.is_file():
        pytest.skip(f"shared recording not found at {SHARED_RECORDING} (a fresh clone has no ../shared)")
    return SHARED_RECORDING


@pytest.fixture(scope="module")
def one_torch_thread():
    """One torch thread for a module: faster for small batches, and immune to other processes on a
    shared machine (OpenMP threads spin-waiting for each other slow down many times there)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
