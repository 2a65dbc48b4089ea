"""A trained planner as a versioned artefact folder (:mod:`lfhcp_data.store.artefact`).

The folder is keyed by a fingerprint of the planner code, the ``[planner]`` table (all but
``loader_workers``, which changes speed only), the device and each dataset's content fingerprint:
the same call twice is a no-op, a killed training resumes from its last checkpoint, and any change
trains again. The CLI's ``train-planner`` is this function.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.reader import Dataset, as_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.artefact import Built, build_artefact, commit_written
from lfhcp_data.store.location import StorePath, is_remote
from lfhcp_data.store.manifest import StageManifest

if TYPE_CHECKING:
    from lfhcp_data.planner.evaluation import PlannerMetrics
    from lfhcp_data.planner.training import StepCallback, StepReport

#: The module whose import graph is the planner's code identity.
PLANNER_CODE = "lfhcp_data.planner.run"
ARTEFACT = "train-planner"


def planner_folder(
    datasets: Sequence[str | Dataset],
    out: str,
    config: PlannerConfig,
    *,
    device: str = "cpu",
    storage_options: dict[str, Any] | None = None,
    on_step: StepCallback | None = None,
    console: Console | None = None,
) -> tuple[StageManifest, bool]:
    """Train the planner on ``datasets`` into the folder ``out`` unless it is complete for this
    fingerprint; returns its manifest and whether this call trained it. A bad dataset is refused
    before any folder is touched; training shows a progress bar on ``console`` and reports each
    step to ``on_step``."""
    if not datasets:
        raise InputError(
            ARTEFACT, "DATASET", "no dataset given", "name one or more published datasets, or --run RUN"
        )
    opened = [as_dataset(source, storage_options) for source in datasets]
    inputs = {f"dataset{i}": dataset.info.fingerprint for i, dataset in enumerate(opened)}

    def fingerprinted(trained: PlannerConfig) -> dict[str, Any]:
        return {"planner": trained.model_dump(mode="json", exclude={"loader_workers"}), "device": device}

    def snapshot_complete(folder: Path, trained: PlannerConfig, metrics: PlannerMetrics) -> None:
        """A snapshot is the planner its shorter schedule trains, so it completes as that folder
        would: the same fingerprint, evaluable like any planner folder."""
        commit_written(
            folder,
            ARTEFACT,
            PLANNER_CODE,
            fingerprinted(trained),
            inputs,
            Built(
                rows={"steps": trained.steps, "test_items": metrics.items},
                counts={f"test_loss.{name}": errors.loss for name, errors in metrics.errors.items()},
                extra={"snapshot_of": str(out), "loader_workers": config.loader_workers},
            ),
            wall_time_s=0.0,
        )

    def build(folder: StorePath) -> Built:
        if is_remote(folder):
            raise InputError(out, "--out", "a planner folder must be local", "give a folder on this machine")
        from lfhcp_data.planner.run import train_planner  # torch and the model load only when training

        with progress_bar(console or Console(quiet=True), ARTEFACT, config.steps, unit="steps") as bar:
            done = [0]

            def step(report: StepReport) -> None:
                bar.advance(
                    report.step - done[0],
                    status=f"loss {report.loss:.4f}, {report.samples_per_s:,.0f} samples/s",
                )
                done[0] = report.step
                if on_step is not None:
                    on_step(report)

            summary = train_planner(
                opened,
                Path(folder),
                config,
                device=device,
                on_step=step,
                on_snapshot=snapshot_complete,
                console=console,
            )
        return Built(
            rows={
                "steps": summary.steps,
                "parameters": summary.parameters,
                "test_items": summary.metrics.items,
            },
            counts={
                "final_train_loss": summary.final_train_loss,
                "final_val_loss": summary.final_val_loss,
                **{f"test_loss.{name}": errors.loss for name, errors in summary.metrics.errors.items()},
            },
            extra={
                "resumed_from": summary.resumed_from,
                "datasets": [ref.__dict__ for ref in summary.datasets],
                "loader_workers": config.loader_workers,
            },
        )

    return build_artefact(out, ARTEFACT, PLANNER_CODE, fingerprinted(config), inputs, build)
