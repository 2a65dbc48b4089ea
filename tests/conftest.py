"""Shared fixtures: the real recording (skipped with a message where ../shared is absent), one torch
thread, and a local S3-compatible server."""

from __future__ import annotations

from collections.abc import Iterator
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


@pytest.fixture(scope="session")
def s3_server() -> Iterator[dict]:
    """A moto S3 server on 127.0.0.1 (random port) with a bucket 'lfhcp'; yields fsspec storage options."""
    moto_server = pytest.importorskip("moto.server")
    s3fs = pytest.importorskip("s3fs")
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
    server.start()
    host, port = server.get_host_and_port()
    options = {"endpoint_url": f"http://{host}:{port}", "key": "testing", "secret": "testing"}
    s3fs.S3FileSystem(**options).mkdir("lfhcp")
    yield options
    server.stop()
