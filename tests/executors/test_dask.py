"""The Dask executors on LocalClusters bound to 127.0.0.1: same bytes as the local pool, a worker
killed mid-shard changes nothing, an unreachable scheduler fails fast, and the executor's own rules."""

from __future__ import annotations

import functools
import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

distributed = pytest.importorskip("distributed")  # imported before any CliRunner swaps the streams

from lfhcp_data.cli import app  # noqa: E402
from lfhcp_data.executors import ExecutorError, LocalExecutor, check_executor, open_executor  # noqa: E402
from lfhcp_data.executors.dask import CONNECT_TIMEOUT_S, DaskExecutor, run_on_worker  # noqa: E402
from lfhcp_data.layout import TMP_PREFIX  # noqa: E402
from lfhcp_data.stages import render as render_stage  # noqa: E402
from tests.executors import faults  # noqa: E402
from tests.runs import TINY  # noqa: E402

pytestmark = pytest.mark.integration  # a Dask LocalCluster

#: TINY, with a filter loose enough that some windows keep critical obstacles (so render draws
#: real scans), several sample tasks and several render and coverage shards.
ARGS = [
    *TINY,
    "--set=filter.max_loss_ratio=10",
    "--set=sample.windows_per_task=16",
    "--set=render.rows_per_chunk=8",
    "--set=render.rows_per_shard=8",
]
PARALLEL = ("sample", "render", "coverage")  # the stages that run tasks on the executor
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> Path:
    """The whole pipeline on the local executor (one process)."""
    run = tmp_path_factory.mktemp("local") / "run"
    result = invoke("generate", "--run", str(run), "--workers", "1", *ARGS)
    assert result.exit_code == 0, result.output
    return run


@pytest.fixture(scope="module")
def cluster():
    """A running two-worker cluster, joined through ``--executor dask --scheduler``."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as c:
        yield c


def upstream_of(local_run: Path, dest: Path, rerun: tuple[str, ...]) -> Path:
    """A copy of the local run without the stages in ``rerun``, which the next command recomputes."""
    shutil.copytree(local_run, dest)
    for stage in rerun:
        shutil.rmtree(dest / stage)
    return dest


def stage_manifest(run: Path, stage: str) -> dict:
    """The parts of a stage's manifest.json that describe its result (not when or how fast it ran)."""
    m = json.loads((run / stage / "manifest.json").read_text())
    return {k: m[k] for k in ("fingerprint", "inputs", "outputs", "rows", "counts")}


def assert_same_render(run: Path, local_run: Path) -> None:
    assert (run / "render" / "manifest.parquet").read_bytes() == (
        local_run / "render" / "manifest.parquet"
    ).read_bytes()
    assert not list((run / "render").glob(f"{TMP_PREFIX}*"))


def test_dask_local_generate_gives_the_local_run_bytes(local_run, tmp_path):
    run = upstream_of(local_run, tmp_path / "run", (*PARALLEL, "report"))
    result = invoke("generate", "--run", str(run), "--executor", "dask-local", "--workers", "2", *ARGS)
    assert result.exit_code == 0, result.output
    assert (
        result.output.count("dask: 2 workers, 2 threads, scheduler tcp://127.0.0.1:") == 1
    )  # one cluster for all of PARALLEL
    assert stage_manifest(local_run, "render")["rows"]["sequences"] > 2 * 8  # several shards, with obstacles
    assert stage_manifest(local_run, "render")["counts"]["critical_sequences"] > 0
    assert_same_render(run, local_run)
    for stage in PARALLEL:
        assert stage_manifest(run, stage) == stage_manifest(local_run, stage), stage
    assert stage_manifest(run, "report")["fingerprint"] == stage_manifest(local_run, "report")["fingerprint"]


def test_a_worker_killed_mid_shard_is_retried_elsewhere_with_the_same_bytes(
    local_run, tmp_path, cluster, monkeypatch
):
    run = upstream_of(local_run, tmp_path / "run", ("render", "coverage", "report"))
    marker = tmp_path / "worker-killed"
    monkeypatch.setattr(
        render_stage, "render_shard", functools.partial(faults.render_dying_once, str(marker), 2)
    )
    result = invoke(
        "render", "--run", str(run), "--executor", "dask", "--scheduler", cluster.scheduler_address, *ARGS
    )
    assert result.exit_code == 0, result.output
    assert marker.exists()  # a worker did die halfway through shard 2
    assert_same_render(run, local_run)
    assert stage_manifest(run, "render") == stage_manifest(local_run, "render")
    verified = invoke("verify", str(run / "render"))
    assert verified.exit_code == 0 and "intact" in verified.output, verified.output


def test_coverage_of_a_dataset_on_a_running_cluster_matches_the_local_pass(local_run, cluster):
    docs = [
        json.loads(invoke("coverage", str(local_run / "render"), "--json", *flags, *ARGS).stdout)
        for flags in ([], ["--executor", "dask", "--scheduler", cluster.scheduler_address])
    ]
    assert docs[0] == docs[1]


def test_an_unreachable_scheduler_fails_fast_before_any_stage(tmp_path):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    start = time.monotonic()
    result = invoke(
        "generate", "--run", str(tmp_path / "run"), "--executor", "dask", "--scheduler", address, *ARGS
    )
    assert result.exit_code == 1
    assert time.monotonic() - start < CONNECT_TIMEOUT_S + 10
    assert f"cannot reach the Dask scheduler at {address}" in result.output and "Fix:" in result.output
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("kind", "scheduler", "says"),
    [
        ("dask", None, "needs the cluster's scheduler"),
        ("local", "tcp://127.0.0.1:8786", "only used by --executor dask"),
        ("dask-local", "tcp://127.0.0.1:8786", "only used by --executor dask"),
        ("mpi", None, "unknown executor"),
    ],
)
def test_impossible_executor_choices_are_clear_errors(kind, scheduler, says):
    with pytest.raises(ExecutorError, match=says):
        check_executor(kind, scheduler)


def test_without_dask_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    with pytest.raises(ExecutorError, match=r"pip install 'lfhcp-data\[dask\]'"):
        check_executor("dask-local", None)
    check_executor("local", None)  # the default needs no Dask


def test_tasks_stay_bounded_in_flight_and_results_match_the_local_pool(cluster):
    pulled, results, in_flight = [0], {}, []

    def tasks():
        for i in range(40):
            pulled[0] += 1
            yield i

    def keep(task: int, result: int) -> None:
        in_flight.append(pulled[0] - len(results))  # submitted and not yet handed over, this one included
        results[task] = result

    with distributed.Client(cluster, set_as_default=False) as client:
        DaskExecutor(client).run(abs, (-i for i in tasks()), keep)
    local: dict[int, int] = {}
    LocalExecutor(1).run(abs, (-i for i in range(40)), local.__setitem__)
    assert results == local
    assert max(in_flight) <= 2 * 2  # two per worker thread


def test_a_task_error_reaches_the_driver_as_itself(cluster):
    with distributed.Client(cluster, set_as_default=False) as client, pytest.raises(ZeroDivisionError):
        DaskExecutor(client, retries=0).run(
            functools.partial(divmod, 1), [1, 0, 2], lambda task, result: None
        )


def test_a_worker_with_another_version_is_refused(cluster):
    with (
        distributed.Client(cluster, set_as_default=False) as client,
        pytest.raises(ExecutorError, match="install lfhcp-data 0.0.0-other"),
    ):
        client.submit(run_on_worker, "0.0.0-other", abs, -1, pure=False).result()


def test_local_executor_runs_a_lone_task_inline():
    seen: list[tuple[int, int]] = []
    with open_executor("local", 4, None, Console(quiet=True)) as executor:
        executor.run(_pid_of, [7], lambda task, pid: seen.append((task, pid)))
    assert seen == [(7, os.getpid())]


def _pid_of(task: int) -> int:
    return os.getpid()
