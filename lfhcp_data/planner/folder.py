"""The model folder of ``train-planner``: what it holds, how it is written, and ``load_planner``.

    model.pt               the weights: a plain state dict, read with torch.load(..., weights_only=True)
    config.json            format lfhcp-planner/1, the PlannerConfig, the datasets (URL, version,
                           fingerprint), parameter count, package version
    training_log.parquet   one row per log interval (LOG_SCHEMA)
    metrics.json           final training and validation loss, test metrics and baselines
    README.md              the model card
    manifest.parquet       path, bytes, sha256 of every other file (as for datasets)
    checkpoint.pt          while training only: the resumable state, removed once the manifest is written

Every file is written atomically. ``load_planner`` refuses a folder without ``config.json`` or of
another major format.
"""

from __future__ import annotations

import io
import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import torch
from pydantic import ValidationError

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.files import folder_rows, manifest_table
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.errors import InputError
from lfhcp_data.layout import MANIFEST_FILE
from lfhcp_data.planner.model import MotionPlannerTransformer, parameter_count
from lfhcp_data.store.atomic import remove, write_bytes, write_text
from lfhcp_data.store.tables import described_field, write_parquet
from lfhcp_data.version import __version__

FORMAT_NAME = "lfhcp-planner"
FORMAT_MAJOR = 1
FORMAT_VERSION = f"{FORMAT_NAME}/{FORMAT_MAJOR}"
WEIGHTS_FILE = "model.pt"
CONFIG_FILE = "config.json"
LOG_FILE = "training_log.parquet"
METRICS_FILE = "metrics.json"
CARD_FILE = "README.md"
CHECKPOINT_FILE = "checkpoint.pt"
LOSS_UNIT = "(m/s)^2 + (rad/s)^2"

LOG_SCHEMA = pa.schema(
    [
        described_field("step", pa.int64(), "optimiser steps done at the end of the interval", "steps"),
        described_field(
            "train_loss",
            pa.float64(),
            "mean training loss over the interval (augmented batches; squared error summed over v and omega, mean over batch, positions, horizon)",
            LOSS_UNIT,
        ),
        described_field(
            "val_loss",
            pa.float64(),
            "loss of the fixed validation items at this step; NaN where not validated",
            LOSS_UNIT,
        ),
        described_field("lr", pa.float64(), "Adam learning rate"),
        described_field(
            "grad_norm", pa.float64(), "mean total L2 norm of the gradient over the interval, before clipping"
        ),
        described_field(
            "samples_per_s",
            pa.float64(),
            "training items per second over the interval, waiting for data included",
            "1/s",
        ),
        described_field(
            "data_wait",
            pa.float64(),
            "share of the interval's step time spent waiting for the next batch",
            "fraction",
        ),
        described_field(
            "wall_time_s", pa.float64(), "training wall time since the run began, over every attempt", "s"
        ),
    ]
)


@dataclass(frozen=True)
class DatasetRef:
    """A dataset a planner was trained on: where it was read, its version and content fingerprint."""

    url: str
    version: str
    fingerprint: str
    format: str

    @classmethod
    def of(cls, dataset: Dataset) -> DatasetRef:
        """The reference of an opened dataset."""
        return cls(dataset.url, dataset.info.version, dataset.info.fingerprint, dataset.info.format)


@dataclass(frozen=True)
class LoadedPlanner:
    """A planner read from its folder: ``model`` in eval mode, called as
    ``model(scans (B, L, 720) m, past_actions (B, L, 2), goal (B, 2)) -> (B, L, N, 2)``."""

    model: MotionPlannerTransformer
    config: PlannerConfig
    datasets: tuple[DatasetRef, ...]
    folder: Path

    @property
    def history(self) -> int:
        """L: scans and past actions per call."""
        return self.config.history

    @property
    def horizon(self) -> int:
        """N: actions predicted per position."""
        return self.config.horizon


def write_weights(folder: Path, model: torch.nn.Module) -> None:
    """``model.pt``: the model's state dict on the CPU."""
    buffer = io.BytesIO()
    torch.save({k: v.detach().cpu() for k, v in model.state_dict().items()}, buffer)
    write_bytes(folder / WEIGHTS_FILE, buffer.getvalue())


def write_config(
    folder: Path, config: PlannerConfig, datasets: list[DatasetRef], model: torch.nn.Module
) -> None:
    """``config.json``: format, configuration, datasets, parameter count and package version."""
    document = {
        "format": FORMAT_VERSION,
        "package_version": __version__,
        "parameters": parameter_count(model),
        "planner": config.model_dump(mode="json"),
        "datasets": [ref.__dict__ for ref in datasets],
    }
    write_text(folder / CONFIG_FILE, json.dumps(document, indent=2) + "\n")


def write_log(folder: Path, log: dict[str, list[float]]) -> None:
    """``training_log.parquet`` from the training loop's columns (LOG_SCHEMA)."""
    write_parquet(pa.Table.from_pydict(log, schema=LOG_SCHEMA), folder / LOG_FILE)


def write_metrics(folder: Path, metrics: dict[str, Any]) -> None:
    """``metrics.json``."""
    write_text(folder / METRICS_FILE, json.dumps(metrics, indent=2) + "\n")


def write_manifest(folder: Path) -> None:
    """``manifest.parquet`` over every file of the folder but the checkpoint, then drop the checkpoint."""
    rows = [row for row in folder_rows(folder) if row.path != CHECKPOINT_FILE]
    write_parquet(manifest_table(rows), folder / MANIFEST_FILE)
    remove(folder / CHECKPOINT_FILE)


def _config_document(folder: Path) -> dict[str, Any]:
    path = folder / CONFIG_FILE
    if not path.is_file():
        problem = "no such folder" if not folder.is_dir() else "missing: not a planner folder"
        raise InputError(str(path), "file", problem, "give the --out folder of lfhcp-data train-planner")
    try:
        document = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(str(path), "json", f"not valid JSON ({exc})", "train the planner again") from None
    found = document.get("format") if isinstance(document, dict) else None
    name, _, major = str(found).partition("/")
    if name != FORMAT_NAME or not major.isdigit():
        raise InputError(
            str(path),
            "format",
            f"{found!r} is not a planner format",
            f"give a folder written by lfhcp-data train-planner ({FORMAT_VERSION})",
        )
    if int(major) != FORMAT_MAJOR:
        newer = int(major) > FORMAT_MAJOR
        raise InputError(
            str(path),
            "format",
            f"{found} is {'newer' if newer else 'older'} than this package reads ({FORMAT_VERSION})",
            "upgrade lfhcp-data" if newer else "train the planner again with this version",
        )
    return document


def load_planner(folder: str | Path, device: torch.device | str = "cpu") -> LoadedPlanner:
    """The planner in ``folder`` on ``device``, in eval mode; refuses a folder of unknown format."""
    folder = Path(folder)
    document = _config_document(folder)
    label = str(folder / CONFIG_FILE)
    try:
        config = PlannerConfig.model_validate(document.get("planner"))
        datasets = tuple(DatasetRef(**ref) for ref in document.get("datasets", []))
    except (ValidationError, TypeError) as exc:
        raise InputError(label, "planner", str(exc).splitlines()[0], "train the planner again") from None
    weights = folder / WEIGHTS_FILE
    try:
        state = torch.load(io.BytesIO(weights.read_bytes()), map_location="cpu", weights_only=True)
        model = MotionPlannerTransformer(config)
        model.load_state_dict(state)
    except FileNotFoundError:
        raise InputError(str(weights), "file", "missing", "train the planner again") from None
    except (OSError, RuntimeError, EOFError, pickle.UnpicklingError, AttributeError) as exc:
        raise InputError(
            str(weights),
            "weights",
            f"unreadable or not this configuration's ({str(exc).splitlines()[0]})",
            "train the planner again",
        ) from None
    return LoadedPlanner(model.to(device).eval(), config, datasets, folder)
