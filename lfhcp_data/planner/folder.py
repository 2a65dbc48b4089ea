"""The model folder of ``train-planner``: what it holds, how it is written, and ``load_planner``.

    model.pt               the weights: a plain state dict, read with torch.load(..., weights_only=True)
    config.json            format lfhcp-planner/1, the PlannerConfig, the datasets (URL, version,
                           fingerprint), parameter count, package version
    training_log.parquet   one row per log interval (LOG_SCHEMA)
    metrics.json           final training and validation loss, test metrics and baselines
    README.md              the model card
    manifest.parquet       path, bytes, sha256 of every other file (as for datasets)
    checkpoint.pt          while training only: the resumable state, removed once the manifest is written
    snapshots/STEP/        with planner.snapshots: a planner folder (model.pt, config.json saying
                           steps = STEP, manifest.parquet) of the weights after STEP steps

Every file is written atomically. ``load_planner`` reads a folder without trusting it: plain files
only, bounded in size, checked against the manifest, the weights never fully unpickled.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import torch
from pydantic import ValidationError

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.dataset.files import FileRow, folder_rows, manifest_table, parse_manifest
from lfhcp_data.dataset.reader import Dataset
from lfhcp_data.errors import InputError
from lfhcp_data.layout import MANIFEST_FILE
from lfhcp_data.models.checkpoint import load_tensors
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
SNAPSHOTS_DIR = "snapshots"
LOSS_UNIT = "(m/s)^2 + (rad/s)^2"
MAX_CONFIG_BYTES = 1 << 20  # config.json: a few kB
MAX_MANIFEST_BYTES = 1 << 20  # manifest.parquet: one short row per file of the folder
WEIGHTS_OVERHEAD = 4 << 20  # torch.save's archive: a record and its alignment per tensor, the pickle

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


def read_plain(path: Path, limit: int, fix: str) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them, opened without following a link
    and without blocking on a pipe; an InputError naming it for a link, a special file, or more bytes."""
    label = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except FileNotFoundError:
        raise InputError(label, "file", "missing", fix) from None
    except OSError as exc:
        problem = (
            "is a symbolic link; a planner folder holds plain files only"
            if exc.errno == errno.ELOOP
            else f"cannot be read ({exc.strerror})"
        )
        raise InputError(label, "file", problem, fix) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(
                label, "file", "is a special file (device, pipe or socket), not a plain file", fix
            )
        if info.st_size > limit:
            raise InputError(
                label, "file", f"{info.st_size:,} bytes, more than the {limit:,} it may hold", fix
            )
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:
        raise InputError(label, "file", f"more than the {limit:,} bytes it may hold", fix)
    return data


def weights_limit(config: PlannerConfig) -> int:
    """The most bytes ``model.pt`` of ``config`` takes: float32 parameters and positional encoding, and
    torch.save's archive around them."""
    encoding = (config.history + config.horizon + 5) * config.embed_dim
    return 4 * (config.parameters() + encoding) + WEIGHTS_OVERHEAD


def _manifest(folder: Path) -> dict[str, FileRow]:
    """The rows of the folder's ``manifest.parquet`` by path."""
    path = folder / MANIFEST_FILE
    data = read_plain(path, MAX_MANIFEST_BYTES, "train the planner again (train-planner writes it last)")
    try:
        rows = parse_manifest(pq.read_table(pa.BufferReader(data)), str(path))
    except InputError as exc:
        raise InputError(exc.file, exc.field, exc.problem, "train the planner again") from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(
            str(path), "file", f"unreadable Parquet ({exc})", "train the planner again"
        ) from None
    return {row.path: row for row in rows}


def _listed_bytes(folder: Path, rel: str, rows: dict[str, FileRow], limit: int) -> bytes:
    """The bytes of file ``rel`` of the folder, refused unless they are the size and sha256 its manifest lists."""
    path = folder / rel
    fix = "train the planner again, or restore the folder's file"
    row = rows.get(rel)
    if row is None:
        raise InputError(str(path), "manifest", f"not listed in {MANIFEST_FILE}", fix)
    data = read_plain(path, limit, fix)
    if len(data) != row.bytes:
        differs = f"{len(data):,} bytes, the folder's {MANIFEST_FILE} lists {row.bytes:,}"
    elif hashlib.sha256(data).hexdigest() != row.sha256:
        differs = f"its sha256 differs from the one the folder's {MANIFEST_FILE} lists"
    else:
        return data
    raise InputError(
        str(path), "manifest", f"{differs}: the file was replaced or changed after training", fix
    )


def _config_document(data: bytes, label: str) -> dict[str, Any]:
    try:
        document = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise InputError(label, "json", f"not valid JSON ({exc})", "train the planner again") from None
    found = document.get("format") if isinstance(document, dict) else None
    name, _, major = str(found).partition("/")
    if name != FORMAT_NAME or not major.isdigit():
        raise InputError(
            label,
            "format",
            f"{found!r} is not a planner format",
            f"give a folder written by lfhcp-data train-planner ({FORMAT_VERSION})",
        )
    if int(major) != FORMAT_MAJOR:
        newer = int(major) > FORMAT_MAJOR
        raise InputError(
            label,
            "format",
            f"{found} is {'newer' if newer else 'older'} than this package reads ({FORMAT_VERSION})",
            "upgrade lfhcp-data" if newer else "train the planner again with this version",
        )
    return document


def load_planner(folder: str | Path, device: torch.device | str = "cpu") -> LoadedPlanner:
    """The planner in ``folder`` on ``device``, in eval mode.

    Trusts nothing in the folder: ``config.json`` and ``model.pt`` must be plain files (no link, no
    device or pipe), of bounded size, with the size and sha256 the folder's ``manifest.parquet``
    lists (so weights put in place of the trained ones are refused, not run); the configuration is
    validated (its sizes bounded) before the network is built, and the weights are read as a plain
    state dict, never a full pickle. Refuses a folder of unknown format.
    """
    folder = Path(folder)
    label = str(folder / CONFIG_FILE)
    if not os.path.lexists(label):
        problem = "no such folder" if not folder.is_dir() else "missing: not a planner folder"
        raise InputError(label, "file", problem, "give the --out folder of lfhcp-data train-planner")
    rows = _manifest(folder)
    document = _config_document(_listed_bytes(folder, CONFIG_FILE, rows, MAX_CONFIG_BYTES), label)
    try:
        config = PlannerConfig.model_validate(document.get("planner"))
    except ValidationError as exc:
        error = exc.errors()[0]
        key = ".".join(["planner", *(str(part) for part in error["loc"])])
        raise InputError(label, key, error["msg"], "train the planner again") from None
    try:
        datasets = tuple(DatasetRef(**ref) for ref in document.get("datasets", []))
    except TypeError as exc:
        raise InputError(label, "datasets", str(exc), "train the planner again") from None
    weights = folder / WEIGHTS_FILE
    state = load_tensors(
        _listed_bytes(folder, WEIGHTS_FILE, rows, weights_limit(config)),
        str(weights),
        "weights",
        "train the planner again",
    )
    model = MotionPlannerTransformer(config)
    try:
        model.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise InputError(
            str(weights),
            "weights",
            f"not this configuration's ({str(exc).splitlines()[0]})",
            "train the planner again",
        ) from None
    return LoadedPlanner(model.to(device).eval(), config, datasets, folder)
