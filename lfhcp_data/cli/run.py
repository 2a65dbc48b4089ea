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
        store, config = resolve(run, pipeline, set_)
        sources = tuple(sources) if sources else None
        run_stages(store, config, options(sources=sources, wait_s=wait, workers=workers, device=device, executor=executor, scheduler=scheduler))

    @app.command()
    @reports_errors
    def ingest(
        sources: SourcesArg = None,
        run: RunOpt = DEFAULT_RUN,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        wait: WaitOpt = 0.0,
    ) -> None:
        """Read odometry recordings into the run's typed 50 Hz table (stage 'ingest')."""
        store, config = resolve(run, pipeline, set_)
        run_stages(store, config, options(sources=tuple(sources) if sources else None, wait_s=wait), ["ingest"])

    for stage in PIPELINE:
        if stage.name not in ("ingest", "coverage"):  # both take a positional argument of their own
            _register_stage(app, stage.name, (type(stage).__doc__ or "").strip().splitlines()[0])


def _register_stage(app: typer.Typer, name: str, summary: str) -> None:
    def command(
        run: RunOpt = DEFAULT_RUN,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        wait: WaitOpt = 0.0,
        workers: WorkersOpt = DEFAULT_WORKERS,
        device: DeviceOpt = "cpu",
        executor: ExecutorOpt = "local",
        scheduler: SchedulerOpt = None,
    ) -> None:
        store, config = resolve(run, pipeline, set_)
        run_stages(store, config, options(wait_s=wait, workers=workers, device=device, executor=executor, scheduler=scheduler), [name])

    command.__doc__ = f"Run stage '{name}' alone (its upstream must be complete): {summary}"
    app.command(name=name)(reports_errors(command))
