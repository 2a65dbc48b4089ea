"""``generate`` (every stage in order) and one command per stage."""

from __future__ import annotations

from typing import Annotated

import typer

from ..stages.registry import PIPELINE
from ..stages.runner import run_stages
from .common import (
    DEFAULT_RUN,
    DEFAULT_WORKERS,
    DeviceOpt,
    ExecutorOpt,
    PipelineOpt,
    RunOpt,
    RunOptionOpt,
    SchedulerOpt,
    SetOpt,
    WaitOpt,
    WorkersOpt,
    options,
    reports_errors,
    resolve,
)

SourcesArg = Annotated[
    list[str] | None,
    typer.Argument(help="Odometry: a pickle, Parquet/CSV, ROS 1 bag, ROS 2 bag, or 'synthetic' (the default)."),
]


def register(app: typer.Typer) -> None:
    """Add ``generate``, ``ingest`` and every other stage's command to ``app``."""

    @app.command()
    @reports_errors
    def generate(
        sources: SourcesArg = None,
        run: RunOpt = DEFAULT_RUN,
        run_option: RunOptionOpt = None,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        wait: WaitOpt = 0.0,
        workers: WorkersOpt = DEFAULT_WORKERS,
        device: DeviceOpt = "cpu",
        executor: ExecutorOpt = "local",
        scheduler: SchedulerOpt = None,
    ) -> None:
        """Run every stage in order, skipping those already complete for the current configuration.

        Without SOURCE, a run reuses the recordings it was built from (a new run uses 'synthetic').
        """
        _execute(None, run, run_option, pipeline, set_, sources=tuple(sources) if sources else None, wait_s=wait,
                 workers=workers, device=device, executor=executor, scheduler=scheduler)

    @app.command()
    @reports_errors
    def ingest(
        sources: SourcesArg = None,
        run: RunOpt = DEFAULT_RUN,
        run_option: RunOptionOpt = None,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        wait: WaitOpt = 0.0,
    ) -> None:
        """Read odometry recordings into the run's typed 50 Hz table (stage 'ingest')."""
        _execute(["ingest"], run, run_option, pipeline, set_, sources=tuple(sources) if sources else None, wait_s=wait)

    for stage in PIPELINE:
        if stage.name not in ("ingest", "coverage"):  # both take a positional argument of their own
            _register_stage(app, stage.name, (type(stage).__doc__ or "").strip().splitlines()[0])


def _execute(names: list[str] | None, run: str, run_option: list[str] | None, pipeline: str, overrides: list[str] | None, **run_options) -> None:  # type: ignore[no-untyped-def]
    """Resolve the run and pipeline, then run the named stages (None: all) with these RunOptions."""
    store, config = resolve(run, run_option, pipeline, overrides)
    run_stages(store, config, options(**run_options), names)


def _register_stage(app: typer.Typer, name: str, summary: str) -> None:
    def command(
        run: RunOpt = DEFAULT_RUN,
        run_option: RunOptionOpt = None,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        wait: WaitOpt = 0.0,
        workers: WorkersOpt = DEFAULT_WORKERS,
        device: DeviceOpt = "cpu",
        executor: ExecutorOpt = "local",
        scheduler: SchedulerOpt = None,
    ) -> None:
        _execute([name], run, run_option, pipeline, set_, wait_s=wait, workers=workers, device=device, executor=executor, scheduler=scheduler)

    command.__doc__ = f"Run stage '{name}' alone (its upstream must be complete): {summary}"
    app.command(name=name)(reports_errors(command))
