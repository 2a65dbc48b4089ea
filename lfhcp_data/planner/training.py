"""The planner's training loop: Adam, gradient clipping, augmentation, validation and exact resume.

Adam (no weight decay, no scheduler, ``LfD_main.py:131``) on the loss of ``evaluation.planner_loss``,
the gradient clipped to ``grad_clip_norm`` (``LfD_main.py:188``); batches from
``mixing.training_loader``, augmented in this process (``batches.augmented``). Every
``log_every`` steps a log row; every ``validate_every`` steps (and after the last) the loss of the
fixed validation items; every ``checkpoint_every`` steps (and after the last) a checkpoint.

Randomness: the initial weights are torch's defaults after ``torch.manual_seed(seed)``, dropout
draws from torch's default generator, the augmentation from its own generator, the data order
from the seed alone (``mixing``). Training runs inside ``torch.random.fork_rng``, so the caller's
generators are left as they were. A checkpoint holds the weights, the optimiser, the step, every
source's cursor, both generators' states (and CUDA's), the log and the elapsed time, so a run
resumed from it ends with the weights of an uninterrupted run, bit for bit, on the same machine,
device and thread count (with ``deterministic``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.errors import InputError
from lfhcp_data.models.checkpoint import load_tensors
from lfhcp_data.models.determinism import deterministic_algorithms
from lfhcp_data.planner.batches import PlannerBatch, augmented, clipped
from lfhcp_data.planner.evaluation import planner_loss
from lfhcp_data.planner.folder import read_plain, weights_limit
from lfhcp_data.planner.mixing import start_cursors, training_loader
from lfhcp_data.planner.model import MotionPlannerTransformer
from lfhcp_data.planner.sources import SplitSources, batch_counts, derived_seed
from lfhcp_data.store.atomic import write_bytes
from lfhcp_data.store.hashing import canonical_json

CHECKPOINT_FORMAT = "lfhcp-planner-checkpoint/1"
AUGMENT_PURPOSE = 1  # derived_seed(seed, AUGMENT_PURPOSE) seeds the augmentation generator
LOG_COLUMNS = (
    "step",
    "train_loss",
    "val_loss",
    "lr",
    "grad_norm",
    "samples_per_s",
    "data_wait",
    "wall_time_s",
)
#: Fields that change speed only: a checkpoint written under other values of them is resumed.
SPEED_ONLY_FIELDS = frozenset({"loader_workers", "snapshots"})
"""Fields that change neither the weights nor the batches: left out of a checkpoint's identity."""

SnapshotCallback = Callable[[int, torch.nn.Module], None]
"""Called with the step and the model after each step of ``config.snapshots``."""


@dataclass(frozen=True)
class StepReport:
    """What the progress callback gets after each step: ``loss`` the step's training loss,
    ``samples_per_s`` the rate since the last log row, ``val_loss`` when this step validated."""

    step: int
    steps: int
    loss: float
    samples_per_s: float
    val_loss: float | None


StepCallback = Callable[[StepReport], None]


@dataclass
class TrainingResult:
    """A finished run: the trained model (train mode), its log columns, the step it resumed from
    (0 for a fresh run) and the training wall time over every attempt."""

    model: MotionPlannerTransformer
    log: dict[str, list[float]]
    resumed_from: int
    wall_time_s: float


def training_identity(config: PlannerConfig, fingerprints: Sequence[str]) -> str:
    """sha256 of what a checkpoint's weights depend on: the configuration (less SPEED_ONLY_FIELDS)
    and the datasets' content fingerprints, in order."""
    payload = {
        "planner": config.model_dump(mode="json", exclude=set(SPEED_ONLY_FIELDS)),
        "datasets": list(fingerprints),
    }
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def arithmetic(precision: str, device: torch.device) -> contextlib.AbstractContextManager[Any]:
    """The forward pass's arithmetic: nothing for fp32, torch.autocast to bfloat16 for bf16."""
    if precision == "bf16":
        return torch.autocast(device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


def validation_loss(
    model: torch.nn.Module,
    batches: Sequence[PlannerBatch],
    max_range: float,
    device: torch.device,
    precision: str = "fp32",
) -> float:
    """Mean training loss over the items of ``batches`` (clipped, eval mode, no gradients), in the
    training's arithmetic ``precision``."""
    total, items = 0.0, 0
    model.eval()
    with torch.no_grad():
        for raw in batches:
            batch = clipped(raw, max_range).to(device)
            with arithmetic(precision, device):
                predicted = model(batch.scans, batch.past_actions, batch.goal)
            total += planner_loss(predicted.float(), batch.targets()).item() * len(batch)
            items += len(batch)
    model.train()
    return total / max(items, 1)


@dataclass
class _Interval:
    """Sums over the steps since the last log row."""

    steps: int = 0
    items: int = 0
    loss: float = 0.0
    grad_norm: float = 0.0
    wait_s: float = 0.0
    busy_s: float = 0.0

    def rate(self) -> float:
        return self.items / self.busy_s if self.busy_s > 0 else 0.0


@dataclass
class _Run:
    """The resumable state besides the model, the optimiser and the generators."""

    step: int
    cursors: np.ndarray
    elapsed_s: float = 0.0
    log: dict[str, list[float]] = field(default_factory=lambda: {c: [] for c in LOG_COLUMNS})


def checkpoint_limit(config: PlannerConfig) -> int:
    """The most bytes ``checkpoint.pt`` of ``config`` takes: the weights and Adam's two moments, and the
    log's rows (eight numbers each) up to the last step."""
    rows = config.steps // config.log_every + 1
    return 3 * weights_limit(config) + 128 * rows


def _load_checkpoint(
    path: Path, identity: str, device: torch.device, config: PlannerConfig
) -> dict[str, Any] | None:
    """The checkpoint at ``path`` for ``identity``, None when there is none; refuses another identity,
    and a link, a special file or more bytes than ``config``'s checkpoint takes (read before parsing)."""
    if not os.path.lexists(path):
        return None
    fix = "delete it to train from the start"
    data = read_plain(path, checkpoint_limit(config), fix)
    payload = load_tensors(data, str(path), "checkpoint", fix, map_location=device)
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise InputError(
            str(path), "format", f"expected {CHECKPOINT_FORMAT}", "delete it to train from the start"
        )
    if payload.get("identity") != identity:
        raise InputError(
            str(path),
            "identity",
            "written for another planner configuration or other datasets",
            "use another --out folder, or delete the checkpoint to train from the start",
        )
    return payload


def train(
    config: PlannerConfig,
    sources: SplitSources,
    val: Sequence[PlannerBatch],
    checkpoint: Path,
    identity: str,
    device: torch.device | str = "cpu",
    on_step: StepCallback | None = None,
    on_snapshot: SnapshotCallback | None = None,
) -> TrainingResult:
    """Train to ``config.steps``, resuming from ``checkpoint`` when it holds this ``identity``'s run;
    ``on_snapshot`` gets the model after each step of ``config.snapshots``."""
    device = torch.device(device)
    counts = batch_counts(sources, config.batch_size)
    cuda = (
        [torch.cuda.current_device() if device.index is None else device.index]
        if device.type == "cuda"
        else []
    )
    with torch.random.fork_rng(devices=cuda), deterministic_algorithms(config.deterministic):
        torch.manual_seed(config.seed)
        model = MotionPlannerTransformer(config).to(device)
        optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
        augment = torch.Generator(device=device).manual_seed(derived_seed(config.seed, AUGMENT_PURPOSE))
        run = _Run(0, start_cursors(len(sources.datasets)))
        saved = _load_checkpoint(checkpoint, identity, device, config)
        if saved is not None:
            model.load_state_dict(saved["model"])
            optimizer.load_state_dict(saved["optimizer"])
            torch.set_rng_state(saved["rng"]["torch"].cpu())
            augment.set_state(saved["rng"]["augment"].cpu())
            if cuda:
                torch.cuda.set_rng_state(saved["rng"]["cuda"].cpu(), cuda[0])
            run = _Run(saved["step"], saved["cursors"].cpu().numpy(), saved["elapsed_s"], saved["log"])
        resumed_from = run.step

        def save() -> None:
            rng = {
                "torch": torch.get_rng_state(),
                "augment": augment.get_state(),
                **({"cuda": torch.cuda.get_rng_state(cuda[0])} if cuda else {}),
            }
            buffer = io.BytesIO()
            torch.save(
                {
                    "format": CHECKPOINT_FORMAT,
                    "identity": identity,
                    "step": run.step,
                    "cursors": torch.from_numpy(run.cursors),
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "rng": rng,
                    "elapsed_s": run.elapsed_s,
                    "log": run.log,
                },
                buffer,
            )
            write_bytes(checkpoint, buffer.getvalue())

        if run.step < config.steps:
            _steps(
                config,
                model,
                optimizer,
                augment,
                run,
                training_loader(
                    sources,
                    counts,
                    config.seed,
                    config.shuffle_chunks,
                    run.cursors,
                    run.step,
                    config.steps,
                    config.loader_workers,
                ),
                val,
                device,
                save,
                on_step,
                on_snapshot,
            )
    return TrainingResult(model, run.log, resumed_from, run.elapsed_s)


def _steps(
    config: PlannerConfig,
    model: MotionPlannerTransformer,
    optimizer: torch.optim.Optimizer,
    augment: torch.Generator,
    run: _Run,
    loader: torch.utils.data.DataLoader,
    val: Sequence[PlannerBatch],
    device: torch.device,
    save: Callable[[], None],
    on_step: StepCallback | None,
    on_snapshot: SnapshotCallback | None,
) -> None:
    """Steps ``run.step + 1 .. config.steps`` on the batches of ``loader``, logging, validating and saving."""
    interval, started = _Interval(), time.perf_counter()
    batches = iter(loader)
    model.train()
    try:
        for step in range(run.step + 1, config.steps + 1):
            begin = time.perf_counter()
            raw = next(batches)
            ready = time.perf_counter()
            assert int(raw["number"]) == step - 1, "the loader served batches out of order"
            batch = augmented(PlannerBatch.from_loader(raw).to(device), config, augment)
            with arithmetic(config.precision, device):
                predicted = model(batch.scans, batch.past_actions, batch.goal)
            loss = planner_loss(predicted.float(), batch.targets())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip_norm)
            optimizer.step()
            loss_value = loss.item()
            done = time.perf_counter()
            interval.steps, interval.items = interval.steps + 1, interval.items + len(batch)
            interval.loss, interval.grad_norm = (
                interval.loss + loss_value,
                interval.grad_norm + grad_norm.item(),
            )
            interval.wait_s, interval.busy_s = interval.wait_s + ready - begin, interval.busy_s + done - begin
            run.step, run.cursors = step, raw["cursors"].numpy().copy()
            last = step == config.steps
            val_loss = (
                validation_loss(model, val, config.max_range, device, config.precision)
                if step % config.validate_every == 0 or last
                else None
            )
            rate = interval.rate()
            if step % config.log_every == 0 or last:
                row = {
                    "step": step,
                    "train_loss": interval.loss / interval.steps,
                    "val_loss": float("nan") if val_loss is None else val_loss,
                    "lr": optimizer.param_groups[0]["lr"],
                    "grad_norm": interval.grad_norm / interval.steps,
                    "samples_per_s": rate,
                    "data_wait": interval.wait_s / interval.busy_s,
                    "wall_time_s": run.elapsed_s + time.perf_counter() - started,
                }
                for key in LOG_COLUMNS:
                    run.log[key].append(row[key])
                interval = _Interval()
            if on_snapshot is not None and step in config.snapshots:
                on_snapshot(step, model)
            if step % config.checkpoint_every == 0 or last:
                now = time.perf_counter()
                run.elapsed_s, started = run.elapsed_s + now - started, now
                save()
            if on_step is not None:
                on_step(StepReport(step, config.steps, loss_value, rate, val_loss))
    finally:
        del batches  # stops the loader's workers
