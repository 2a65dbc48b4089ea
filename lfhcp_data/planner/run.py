"""``train_planner``: train the planner on published datasets, evaluate it on their test split, and
write the model folder (``folder``). The CLI's ``train-planner`` wraps it."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.console import Console
from rich.table import Table

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.reader import Dataset, as_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.models.device import resolve_device
from lfhcp_data.planner.card import PREDICTOR_NAMES, render_card
from lfhcp_data.planner.evaluation import PREDICTORS, PlannerMetrics, evaluate, training_mean_action
from lfhcp_data.planner.folder import (
    CARD_FILE,
    CHECKPOINT_FILE,
    SNAPSHOTS_DIR,
    DatasetRef,
    write_config,
    write_log,
    write_manifest,
    write_metrics,
    write_weights,
)
from lfhcp_data.planner.mixing import CACHE_MARGIN
from lfhcp_data.planner.model import parameter_count
from lfhcp_data.planner.sources import batch_counts, derived_seed, every_batch, open_sources, subset_batches
from lfhcp_data.planner.training import StepCallback, train, training_identity
from lfhcp_data.store.atomic import clean_temporaries, write_text

VAL_PURPOSE, TEST_PURPOSE = 2, 3  # derived_seed(seed, purpose) draws the validation and test subsets

SnapshotWritten = Callable[[Path, PlannerConfig, PlannerMetrics], None]
"""Called with a snapshot's folder once its files are written, the configuration it was trained
with (``steps`` = the snapshot's step) and its test metrics."""


@dataclass(frozen=True)
class TrainingSummary:
    """What ``train_planner`` did: the folder, steps (and the step it resumed from), parameter count,
    final training and validation losses, training wall time (s) and the test metrics."""

    out: Path
    steps: int
    resumed_from: int
    parameters: int
    final_train_loss: float
    final_val_loss: float
    wall_time_s: float
    metrics: PlannerMetrics
    datasets: tuple[DatasetRef, ...]


def print_metrics(console: Console, metrics: PlannerMetrics) -> None:
    """The test metrics as a table: loss and MSE of the first and last horizon step, per predictor."""
    horizon = len(metrics.errors["planner"].mse)
    table = Table(title=f"test split: {metrics.items:,} items")
    for column in (
        "predictor",
        "loss",
        "v MSE step 1",
        f"v MSE step {horizon}",
        "omega MSE step 1",
        f"omega MSE step {horizon}",
    ):
        table.add_column(column, justify="left" if column == "predictor" else "right")
    for name in PREDICTORS:
        mse = metrics.errors[name].mse
        table.add_row(
            PREDICTOR_NAMES[name],
            f"{metrics.errors[name].loss:.5f}",
            *(f"{x:.5f}" for x in (mse[0, 0], mse[-1, 0], mse[0, 1], mse[-1, 1])),
        )
    console.print(table)


def train_planner(
    datasets: Sequence[str | Dataset],
    out: Path,
    config: PlannerConfig,
    *,
    storage_options: dict[str, Any] | None = None,
    device: str | torch.device = "cpu",
    on_step: StepCallback | None = None,
    on_snapshot: SnapshotWritten | None = None,
    console: Console | None = None,
) -> TrainingSummary:
    """Train on the train splits of ``datasets`` (paths, URLs or opened datasets, mixed as ``config`` says), resuming
    from a checkpoint in ``out`` for the same configuration and datasets, evaluate on their test
    splits against both baselines, and write the model folder ``out``. Each step of
    ``config.snapshots`` writes a planner folder of its own under ``out/snapshots/STEP`` and then
    calls ``on_snapshot`` with it.

    Refuses (InputError) a dataset of an unknown major format, one without scans, cmd and goal, one
    whose split holds no item, a checkpoint of another configuration, and an absent CUDA device.
    """
    if not datasets:
        raise InputError(
            "train-planner",
            "DATASET",
            "no dataset given",
            "name one or more published datasets (paths or URLs)",
        )
    device = resolve_device(device)
    opened = [as_dataset(source, storage_options) for source in datasets]
    refs = tuple(DatasetRef.of(dataset) for dataset in opened)
    train_sources = open_sources(
        opened, "train", config, storage_options, cache_chunks=config.shuffle_chunks + CACHE_MARGIN
    )
    val_sources, test_sources = (
        open_sources(opened, split, config, storage_options) for split in ("val", "test")
    )
    batch_counts(train_sources, config.batch_size)  # refuse a mix that starves a source before any work
    val = subset_batches(
        val_sources, config.val_batches, config.batch_size, derived_seed(config.seed, VAL_PURPOSE)
    )

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clean_temporaries(out)
    identity = training_identity(config, [ref.fingerprint for ref in refs])

    @functools.cache
    def mean_action() -> np.ndarray:
        """(2,) the mean-action baseline: one pass over the training targets, at the first test."""
        return training_mean_action(train_sources)

    def test_metrics(model: torch.nn.Module) -> PlannerMetrics:
        """The model and both baselines on the test items (the same items at every call)."""
        tests = (
            every_batch(test_sources, config.batch_size, config.loader_workers)
            if config.test_batches == 0
            else subset_batches(
                test_sources, config.test_batches, config.batch_size, derived_seed(config.seed, TEST_PURPOSE)
            )
        )
        return evaluate(model, tests, mean_action(), config.max_range, device)

    def snapshot(step: int, model: torch.nn.Module) -> None:
        folder = out / SNAPSHOTS_DIR / str(step)
        as_trained = config.model_copy(update={"steps": step, "snapshots": ()})
        metrics = test_metrics(model)
        write_weights(folder, model)
        write_config(folder, as_trained, list(refs), model)
        write_metrics(
            folder, {"steps": step, "beats_baselines": metrics.beats_baselines(), "test": metrics.to_json()}
        )
        write_manifest(folder)
        if on_snapshot is not None:
            on_snapshot(folder, as_trained, metrics)

    result = train(config, train_sources, val, out / CHECKPOINT_FILE, identity, device, on_step, snapshot)
    metrics = test_metrics(result.model)
    final_train, final_val = result.log["train_loss"][-1], result.log["val_loss"][-1]
    parameters = parameter_count(result.model)

    write_weights(out, result.model)
    write_config(out, config, list(refs), result.model)
    write_log(out, result.log)
    write_metrics(
        out,
        {
            "steps": config.steps,
            "final_train_loss": final_train,
            "final_val_loss": final_val,
            "wall_time_s": result.wall_time_s,
            "beats_baselines": metrics.beats_baselines(),
            "test": metrics.to_json(),
        },
    )
    write_text(
        out / CARD_FILE,
        render_card(
            config, refs, parameters, config.steps, final_train, final_val, result.wall_time_s, metrics
        ),
    )
    write_manifest(out)
    if console is not None:
        print_metrics(console, metrics)
    return TrainingSummary(
        out,
        config.steps,
        result.resumed_from,
        parameters,
        final_train,
        final_val,
        result.wall_time_s,
        metrics,
        refs,
    )
