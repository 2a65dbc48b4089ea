"""Shared fixtures: the real recording (skipped with a message where ../shared is absent), the tiny
run (built once per session, copied per test), one torch thread, and a local S3-compatible server."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
os.environ.setdefault(
    "OMP_WAIT_POLICY", "PASSIVE"
)  # as lfhcp_data sets it; tests import torch first in places
#: Fixtures that make a test an integration test (a pipeline run or a server), whatever its module says.
INTEGRATION_FIXTURES = frozenset({"tiny_run", "tiny_run_template", "s3_server"})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that uses an integration fixture, so ``-m "not integration"`` is the unit tier."""
    for item in items:
        if INTEGRATION_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.integration)


SHARED_RECORDING = REPO.parent / "shared" / "data" / "jackal-odometry-1ms.p"


@pytest.fixture(scope="session")
def shared_recording() -> Path:
    """The real 50 Hz Jackal recording, or a skip saying where it was looked for."""
    if not SHARED_RECORDING.is_file():
        pytest.skip(f"shared recording not found at {SHARED_RECORDING} (a fresh clone has no ../shared)")
    return SHARED_RECORDING


@pytest.fixture(scope="session")
def tiny_run_template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The TINY run (tests/runs.py), every stage complete, built once per test run and shared by
    every pytest-xdist worker (the first to ask builds it under a lock): never modify it."""
    from filelock import FileLock

    from tests.runs import build_tiny_run

    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        return build_tiny_run(tmp_path_factory.mktemp("tiny") / "run")
    shared = tmp_path_factory.getbasetemp().parent  # this test run's folder, above every worker's own
    run = shared / "tiny" / "run"
    with FileLock(str(shared / "tiny.lock")):
        if not (run / "report" / "_COMPLETE").is_file():
            shutil.rmtree(run.parent, ignore_errors=True)  # a build a failed worker left half done
            build_tiny_run(run)
    return run


@pytest.fixture
def tiny_run(tiny_run_template: Path, tmp_path: Path) -> Path:
    """A copy of the TINY run of this test's own, to change or damage."""
    return Path(shutil.copytree(tiny_run_template, tmp_path / "run", symlinks=True))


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
