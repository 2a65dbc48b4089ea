"""``generate`` (every stage in order) and one command per stage, all with the same options."""

from __future__ import annotations

from typing import Annotated

import typer

from ..config.run_pipeline import RunPipeline
from ..stages.registry import PIPELINE
from ..stages.runner import run_stages
from .options import Execution, PipelineChoice, RunStore, command

app = typer.Typer()

SourcesArg = Annotated[
    list[str] | None,
    typer.Argument(help="Odometry: a pickle, Parquet/CSV, ROS 1 bag, ROS 2 bag, or 'synthetic' (the default).", show_default=False),
]


def execute(names: list[str] | None, store: RunStore, choice: PipelineChoice, execution: Execution, sources: list[str] | None = None) -> None:
    """Resolve the run and its pipeline, then run the named stages (None: all), recording the pipeline in the run."""
    run = store.run_dir()
    options = execution.options(sources=tuple(sources) if sources else None)
    pipeline = choice.resolve(run).pipeline
    run_stages(run, pipeline.config, options, names, record=RunPipeline.of(pipeline))


@app.command()
@command
def generate(sources: SourcesArg = None, *, store: RunStore, choice: PipelineChoice, execution: Execution) -> None:
    """Run every stage in order, skipping those already complete for the current configuration.

    Without SOURCE, a run reuses the recordings it was built from (a new run uses 'synthetic');
    without --pipeline, it uses the pipeline it was made with.
    """
    execute(None, store, choice, execution, sources)


@app.command()
@command
def ingest(sources: SourcesArg = None, *, store: RunStore, choice: PipelineChoice, execution: Execution) -> None:
    """Read odometry recordings into the run's typed 50 Hz table (stage 'ingest')."""
    execute(["ingest"], store, choice, execution, sources)


def _stage_command(name: str, summary: str) -> None:
    def stage_command(*, store: RunStore, choice: PipelineChoice, execution: Execution) -> None:
        execute([name], store, choice, execution)

    stage_command.__doc__ = f"Run stage '{name}' alone (its upstream must be complete): {summary}"
    app.command(name=name)(command(stage_command))


for _stage in PIPELINE:
    if _stage.name not in ("ingest", "coverage"):  # both take a positional argument of their own
        _stage_command(_stage.name, (type(_stage).__doc__ or "").strip().splitlines()[0])
