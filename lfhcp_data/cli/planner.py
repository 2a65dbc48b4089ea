"""``train-planner``: the paper's transformer planner trained on published datasets or a run, versioned
(:func:`lfhcp_data.planner.artefact.planner_folder`)."""

from __future__ import annotations

from typing import Annotated

import typer

from lfhcp_data.cli.options import Device, PipelineChoice, Storage, checked_device, command, console
from lfhcp_data.config.pipeline import DEFAULT_PIPELINE, load_pipeline
from lfhcp_data.dataset.publish import run_dataset
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.planner.artefact import planner_folder
from lfhcp_data.store.run import RunDir

app = typer.Typer()


@app.command(name="train-planner")
@command
def train_planner_command(
    datasets: Annotated[
        list[str] | None,
        typer.Argument(
            help="Published datasets (folders or fsspec URLs), mixed as planner.dataset_weights says.",
            show_default=False,
        ),
    ] = None,
    *,
    out: Annotated[
        str,
        typer.Option(
            "--out",
            help="The planner folder (local): weights, config, training log, metrics, card, manifest.",
        ),
    ],
    run: Annotated[
        str | None,
        typer.Option(
            "--run",
            help="Also train on this run's rendered dataset (unpublished); its pipeline's [planner] table is the default.",
        ),
    ] = None,
    device: Device,
    choice: PipelineChoice,
    storage: Storage,
) -> None:
    """Train the transformer planner on DATASET... (and/or --run) into a versioned planner folder.

    The folder holds the weights, the configuration, the training log, test metrics against two
    baselines, a card and a manifest; the same command twice is a no-op, a killed one resumes.
    """
    checked_device(device.device_name)
    storage.configure(*(datasets or []))
    sources: list[str | Dataset] = list(datasets or [])
    if run is not None:
        store = RunDir(run, storage.options)
        sources.append(run_dataset(store))
        config = choice.resolve(store, announce=False).pipeline.config.planner
    else:
        config = load_pipeline(choice.pipeline or DEFAULT_PIPELINE, choice.overrides).config.planner

    manifest, built = planner_folder(sources, out, config, device=device.device_name, console=console)
    console.print(
        f"[green]✓[/] train-planner: {'done' if built else 'complete, skipped'} ({manifest.fingerprint[:12]}) -> {out}",
        highlight=False,
    )
