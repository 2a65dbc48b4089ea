"""ExecutorPool: one executor per run, opened on first use and closed when the run ends."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from rich.console import Console
from typer.testing import CliRunner

from lfhcp_data.cli import app
from lfhcp_data.config.pipeline import PipelineConfig
from lfhcp_data.executors import ExecutorPool, LocalExecutor, factory
from lfhcp_data.stages import runner
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.store.run import RunDir
from tests.runs import TINY

QUIET = Console(quiet=True)


class Opens:
    """A fake ``factory.open_executor`` that counts opens and closes (and can fail its next opens)."""

    def __init__(self, fail: int = 0):
        self.opened, self.closed, self.fail = 0, 0, fail

    @contextmanager
    def __call__(
        self, kind: str, workers: int, scheduler: str | None, console: Console
    ) -> Iterator[LocalExecutor]:
        if self.fail:
            self.fail -= 1
            raise OSError("cluster did not start")
        self.opened += 1
        try:
            yield LocalExecutor(workers)
        finally:
            self.closed += 1


@pytest.fixture
def opens(monkeypatch) -> Opens:
    fake = Opens()
    monkeypatch.setattr(factory, "open_executor", fake)
    return fake


def test_a_pool_nobody_leases_opens_nothing(opens):
    with ExecutorPool("local", 2, None, QUIET):
        pass
    assert (opens.opened, opens.closed) == (0, 0)


def test_leases_in_the_scope_share_one_executor_closed_when_the_scope_ends(opens):
    with ExecutorPool("local", 2, None, QUIET) as pool:
        with pool.lease() as first:
            pass
        with pool.lease() as second:
            pass
        assert first is second
        assert (opens.opened, opens.closed) == (1, 0)
    assert (opens.opened, opens.closed) == (1, 1)


def test_an_error_in_the_scope_still_closes_the_executor(opens):
    pool = ExecutorPool("local", 2, None, QUIET)
    with pytest.raises(KeyError), pool, pool.lease():
        raise KeyError("stage failed")
    assert (opens.opened, opens.closed) == (1, 1)


def test_a_lease_outside_the_scope_closes_when_it_ends(opens):
    pool = ExecutorPool("local", 2, None, QUIET)
    with pool.lease() as first:
        assert (opens.opened, opens.closed) == (1, 0)
    assert (opens.opened, opens.closed) == (1, 1)
    with pool.lease() as second:
        pass
    assert first is not second and (opens.opened, opens.closed) == (2, 2)


def test_a_failed_open_is_retried_on_the_next_lease(opens):
    opens.fail = 1
    with ExecutorPool("local", 2, None, QUIET) as pool:
        with pytest.raises(OSError, match="did not start"), pool.lease():
            pass
        with pool.lease() as executor:
            assert isinstance(executor, LocalExecutor)
        assert (opens.opened, opens.closed) == (1, 0)
    assert (opens.opened, opens.closed) == (1, 1)


def test_run_options_lease_from_their_own_pool(opens):
    options = RunOptions(console=QUIET, workers=3)
    assert options.pool.workers == 3 and options.pool.kind == "local"
    with options.open_executor() as executor:  # outside a run: opened and closed for this block, as before
        assert isinstance(executor, LocalExecutor)
    assert (opens.opened, opens.closed) == (1, 1)
    other = dataclasses.replace(options, workers=1)
    assert other.pool is not options.pool and other.pool.workers == 1
    assert other == dataclasses.replace(options, workers=1)  # the pool is not part of equality


class Parallel(Stage):
    """A stage that runs a task on the run's executor, as sample, render and coverage do."""

    def __init__(self, name: str, upstream: tuple[str, ...] = ()):
        self.name, self.upstream = name, upstream  # type: ignore[misc]

    def config(self, pipeline: PipelineConfig):
        return pipeline.report  # any table: the fingerprint only needs one

    def run(self, ctx: StageContext) -> StageResult:
        seen: list[int] = []
        with ctx.options.open_executor() as executor:
            executor.run(abs, [-1], lambda task, result: seen.append(result))
        (ctx.out / "out.txt").write_text(str(seen))
        return StageResult(rows={"tasks": len(seen)})


def test_a_run_opens_the_executor_once_for_its_parallel_stages_and_a_skipped_run_not_at_all(opens, tmp_path):
    run, config = RunDir(tmp_path / "run"), PipelineConfig()
    stages = [Parallel("first"), Parallel("second", ("first",))]
    manifests = runner.run_stages(run, config, RunOptions(console=QUIET), stages=stages)
    assert [m.rows["tasks"] for m in manifests] == [1, 1]
    assert (opens.opened, opens.closed) == (1, 1)
    runner.run_stages(run, config, RunOptions(console=QUIET), stages=stages)  # both complete: skipped
    assert (opens.opened, opens.closed) == (1, 1)


@pytest.mark.integration  # runs stages through the CLI
def test_generate_opens_one_executor_for_sample_render_and_coverage(monkeypatch, tmp_path):
    real, opened = factory.open_executor, []

    def counting(kind: str, workers: int, scheduler: str | None, console: Console):
        opened.append(kind)
        return real(kind, workers, scheduler, console)

    monkeypatch.setattr(factory, "open_executor", counting)
    result = CliRunner().invoke(
        app, ["generate", "--run", str(tmp_path / "run"), "--workers", "1", *TINY], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    assert all(
        (tmp_path / "run" / stage / "manifest.json").is_file() for stage in ("sample", "render", "coverage")
    )
    assert opened == ["local"]
