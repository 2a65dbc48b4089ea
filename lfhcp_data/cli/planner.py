"""``train-planner``: the paper's transformer planner trained on published datasets or a run, versioned.

The output folder is an artefact folder (:mod:`lfhcp_data.store.artefact`) keyed by a fingerprint of
the planner code, the ``[planner]`` table (all but ``loader_workers``, which changes speed only),
the device, and each dataset's content fingerprint: the same command twice is a no-op, a killed one
resumes from its last checkpoint, and any change trains again.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..config.pipeline import DEFAULT_PIPELINE, load_pipeline
from ..dataset.publish import run_dataset
from ..dataset.reader import Dataset, as_dataset
from ..errors import InputError
from ..progress import progress_bar
from ..store.artefact import Built, build_artefact
from ..store.location import StorePath, is_remote
from ..store.run import RunDir
from .options import DEVICE, PipelineChoice, Storage, command, console

if TYPE_CHECKING:
    from ..planner.training import StepReport

app = typer.Typer()

#: The module whose import graph is the planner's code identity.
PLANNER_CODE = "lfhcp_data.planner.run"


@app.command(name="train-planner")
@command
def train_planner_command(
    datasets: Annotated[list[str] | None, typer.Argument(help="Published datasets (folders or fsspec URLs), mixed as planner.dataset_weights says.", show_default=False)] = None,
    *,
    out: Annotated[str, typer.Option("--out", help="The planner folder (local): weights, config, training log, metrics, card, manifest.")],
    run: Annotated[str | None, typer.Option("--run", help="Also train on this run's rendered dataset (unpublished); its pipeline's [planner] table is the default.")] = None,
    device: Annotated[str, typer.Option("--device", help="Torch device: cpu, or cuda when present.")] = "cpu",
    choice: PipelineChoice,
    storage: Storage,
) -> None:
    """Train the transformer planner on DATASET... (and/or --run), test it against two baselines, write a versioned planner folder."""
    if not DEVICE.match(device):
        raise InputError("--device", device, "not a torch device", "use cpu or cuda")
    storage.configure(*(datasets or []))
    sources: list[str | Dataset] = list(datasets or [])
    if run is not None:
        store = RunDir(run, storage.options)
        sources.append(run_dataset(store))
        config = choice.resolve(store, announce=False).pipeline.config.planner
    else:
        config = load_pipeline(choice.pipeline or DEFAULT_PIPELINE, choice.overrides).config.planner
    if not sources:
        raise InputError("train-planner", "DATASET", "no dataset given", "name one or more published datasets, or --run RUN")
    opened = [as_dataset(source) for source in sources]  # a bad dataset fails here, before any folder is touched
    inputs = {f"dataset{i}": dataset.info.fingerprint for i, dataset in enumerate(opened)}
    fingerprinted = {"planner": config.model_dump(mode="json", exclude={"loader_workers"}), "device": device}

    def build(folder: StorePath) -> Built:
        if is_remote(folder):
            raise InputError(out, "--out", "a planner folder must be local", "give a folder on this machine")
        from ..planner import train_planner  # torch and the model load only when training

        with progress_bar(console, "train-planner", config.steps, unit="steps") as bar:
            done = [0]

            def on_step(report: StepReport) -> None:
                bar.advance(report.step - done[0], status=f"loss {report.loss:.4f}, {report.samples_per_s:,.0f} samples/s")
                done[0] = report.step

            summary = train_planner(opened, Path(folder), config, device=device, on_step=on_step, console=console)
        return Built(
            rows={"steps": summary.steps, "parameters": summary.parameters, "test_items": summary.metrics.items},
            counts={"final_train_loss": summary.final_train_loss, "final_val_loss": summary.final_val_loss,
                    **{f"test_loss.{name}": errors.loss for name, errors in summary.metrics.errors.items()}},
            extra={"resumed_from": summary.resumed_from, "datasets": [ref.__dict__ for ref in summary.datasets],
                   "loader_workers": config.loader_workers},
        )

    manifest, built = build_artefact(out, "train-planner", PLANNER_CODE, fingerprinted, inputs, build)
    console.print(f"[green]✓[/] train-planner: {'done' if built else 'complete, skipped'} ({manifest.fingerprint[:12]}) -> {out}", highlight=False)
