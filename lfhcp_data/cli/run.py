"""``generate`` (every stage in order) and one command per stage, each with the options it uses."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from lfhcp_data.cli import COMMANDS
from lfhcp_data.cli.options import (
    Cluster,
    Device,
    PipelineChoice,
    RunStore,
    Wait,
    Workers,
    command,
    run_options,
)
from lfhcp_data.config.run_pipeline import RunPipeline
from lfhcp_data.stages.base import Stage
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.registry import PIPELINE
from lfhcp_data.stages.runner import run_stages

app = typer.Typer()

SourcesArg = Annotated[
    list[str] | None,
    typer.Argument(
        help="Odometry: a pickle, Parquet/CSV, ROS 1 bag, ROS 2 bag, or 'synthetic' (the default).",
        show_default=False,
    ),
]
SourceFormatOpt = Annotated[
    str | None,
    typer.Option(
        "--source-format",
        help="Read every SOURCE with this format (pickle, parquet, csv, rosbag, a registered plugin, or package.module:FORMAT) "
        "instead of choosing by suffix; the same as --set ingest.source_format=NAME.",
        show_default=False,
    ),
]
#: The option groups of a stage command, by what the stage uses (Stage.uses).
USES_GROUPS: dict[str, dict[str, type]] = {
    "workers": {"workers": Workers, "cluster": Cluster},
    "device": {"device": Device},
}


def execute(names: list[str] | None, store: RunStore, choice: PipelineChoice, options: RunOptions) -> None:
    """Resolve the run and its pipeline, then run the named stages (None: all), recording the pipeline in the run."""
    run = store.run_dir()
    pipeline = choice.resolve(run).pipeline
    run_stages(run, pipeline.config, options, names, record=RunPipeline.of(pipeline))


@app.command()
@command
def generate(
    sources: SourcesArg = None,
    *,
    source_format: SourceFormatOpt = None,
    store: RunStore,
    choice: PipelineChoice,
    wait: Wait,
    workers: Workers,
    cluster: Cluster,
    device: Device,
) -> None:
    """Run every stage in order, skipping those already complete for the current configuration.

    Without SOURCE, a run reuses the recordings it was built from (a new run uses 'synthetic');
    without --pipeline, it uses the pipeline it was made with.
    """
    execute(
        None,
        store,
        with_format(choice, source_format),
        run_options(wait, workers, cluster, device, sources=tuple(sources) if sources else None),
    )


@app.command()
@command
def ingest(
    sources: SourcesArg = None,
    *,
    source_format: SourceFormatOpt = None,
    store: RunStore,
    choice: PipelineChoice,
    wait: Wait,
) -> None:
    """Read odometry recordings into the run's typed 50 Hz table.

    Runs stage 'ingest' alone; without SOURCE, a run reuses the recordings it was built from.
    """
    execute(
        ["ingest"],
        store,
        with_format(choice, source_format),
        run_options(wait, sources=tuple(sources) if sources else None),
    )


def with_format(choice: PipelineChoice, source_format: str | None) -> PipelineChoice:
    """``choice`` with ``--source-format`` as the override it stands for."""
    return (
        choice
        if source_format is None
        else PipelineChoice(choice.pipeline, (*choice.overrides, f"ingest.source_format={source_format}"))
    )


def _stage_command(stage: Stage) -> None:
    """Register the command that runs ``stage`` alone, with the option groups of what it uses."""
    groups = {"wait": Wait} | {
        name: group for use in sorted(stage.uses) for name, group in USES_GROUPS[use].items()
    }

    def stage_command(*, store: RunStore, choice: PipelineChoice, **chosen: Any) -> None:
        execute([stage.name], store, choice, run_options(**chosen))

    stage_command.__doc__ = (
        f"{COMMANDS[stage.name].summary}\n\nRuns stage '{stage.name}' alone; its upstream stages must be complete "
        "(lfhcp-data generate runs them all)."
    )
    app.command(name=stage.name)(command(stage_command, groups))


for _stage in PIPELINE:
    if _stage.name not in ("ingest", "coverage"):  # both take a positional argument of their own
        _stage_command(_stage)
