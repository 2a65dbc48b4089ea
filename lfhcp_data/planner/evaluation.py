"""Test-split metrics of a planner against the two trivial baselines, on the same windows.

For every item and every position (all L are supervised) the squared error of each of the N
predicted actions, for v and for omega apart: ``mse`` (N, 2) is its mean over items and positions,
``mse_last`` (N, 2) the same at the last position only (the one a deployed planner acts on,
``LfD_2D/run_policy.py``), ``loss`` the training loss (summed over v and omega, mean over the rest,
``LfD_main.py:169``). Baselines: ``last_action`` repeats each position's own past action for all N
steps; ``train_mean`` always predicts the mean target action of the training split.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import torch
import zarr

from lfhcp_data.dataset.format import STEPS
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.planner.batches import PlannerBatch, clipped
from lfhcp_data.planner.sources import SplitSources

PREDICTORS = ("planner", "last_action", "train_mean")


def planner_loss(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The training loss: squared error summed over (v, omega), mean over batch, positions and
    horizon (``LfD_main.py:169``). Both (B, L, N, 2)."""
    return (predicted - target).square().sum(-1).mean()


@dataclass(frozen=True)
class HorizonErrors:
    """Errors of one predictor: mse and mse_last (N, 2) float64 ((m/s)^2, (rad/s)^2), loss ()."""

    mse: np.ndarray
    mse_last: np.ndarray

    @property
    def loss(self) -> float:
        """The training loss of these errors: mse summed over (v, omega), mean over the horizon."""
        return float(self.mse.sum(-1).mean())

    def to_json(self) -> dict[str, object]:
        """JSON form: per horizon step lists for v and omega, and the loss."""
        return {
            "loss": self.loss,
            "mse_v": self.mse[:, 0].tolist(),
            "mse_omega": self.mse[:, 1].tolist(),
            "mse_last_v": self.mse_last[:, 0].tolist(),
            "mse_last_omega": self.mse_last[:, 1].tolist(),
        }


@dataclass(frozen=True)
class PlannerMetrics:
    """Every predictor's errors on the same ``items`` test items; ``train_mean_action`` (2,) the constant."""

    items: int
    train_mean_action: np.ndarray
    errors: dict[str, HorizonErrors]

    def beats_baselines(self) -> bool:
        """Whether the planner's loss is below both baselines' losses."""
        return all(self.errors["planner"].loss < self.errors[name].loss for name in PREDICTORS[1:])

    def to_json(self) -> dict[str, object]:
        """JSON form of every predictor's errors."""
        return {
            "items": self.items,
            "train_mean_action": self.train_mean_action.tolist(),
            **{name: errors.to_json() for name, errors in self.errors.items()},
        }


def target_step_weights(history: int, horizon: int) -> np.ndarray:
    """(47,) how often each step of a sequence is a target over all its items, positions and horizon steps."""
    weights = np.zeros(STEPS, np.int64)
    for t in range(history, STEPS - horizon + 1):  # the loader's current steps
        for position in range(history):
            np.add.at(weights, t - history + 1 + position + np.arange(horizon), 1)
    return weights


def mean_target_action(dataset: LfHCPDataset) -> np.ndarray:
    """(2,) float64 mean target action (v m/s, omega rad/s) over every item, position and horizon
    step of ``dataset``, reading only its ``cmd`` array, a shard at a time."""
    weights = target_step_weights(dataset.history, dataset.horizon).astype(np.float64)
    cmd = dataset.dataset.group()["cmd"]
    assert isinstance(cmd, zarr.Array), "the reader checked dataset.zarr's arrays"
    block = dataset.dataset.info.rows_per_shard
    total = np.zeros(2, np.float64)
    for start in range(0, cmd.shape[0], block):
        rows = dataset.sequences[(dataset.sequences >= start) & (dataset.sequences < start + block)]
        if len(rows):
            total += np.einsum(
                "j,njc->c", weights, np.asarray(cmd[start : start + block], np.float64)[rows - start]
            )
    return total / (len(dataset.sequences) * weights.sum())


def training_mean_action(sources: SplitSources) -> np.ndarray:
    """(2,) float64 mean target action of the training mix: each source's mean, weighted as mixed."""
    return np.sum([w * mean_target_action(d) for d, w in zip(sources.datasets, sources.weights)], axis=0)


class _ErrorSums:
    """Running sums of squared errors per horizon step and component, all positions and the last."""

    def __init__(self, horizon: int):
        self.all, self.last, self.count, self.rows = np.zeros((horizon, 2)), np.zeros((horizon, 2)), 0, 0

    def add(self, predicted: torch.Tensor, target: torch.Tensor) -> None:
        squared = (predicted - target).double().square()  # (B, L, N, 2)
        self.all += squared.sum((0, 1)).cpu().numpy()
        self.last += squared[:, -1].sum(0).cpu().numpy()
        self.count += squared.shape[0] * squared.shape[1]
        self.rows += squared.shape[0]

    def errors(self) -> HorizonErrors:
        return HorizonErrors(self.all / max(self.count, 1), self.last / max(self.rows, 1))


def evaluate(
    model: torch.nn.Module,
    batches: Iterable[PlannerBatch],
    train_mean: np.ndarray,
    max_range: float,
    device: torch.device | str = "cpu",
) -> PlannerMetrics:
    """The planner (in eval mode, no gradients) and both baselines on every item of ``batches``,
    scans clipped to ``max_range`` m; ``train_mean`` (2,) the training split's mean action."""
    mean = torch.as_tensor(train_mean, dtype=torch.float32, device=device)
    sums: dict[str, _ErrorSums] | None = None
    was_training = model.training
    model.eval()
    with torch.no_grad():
        for raw in batches:
            batch = clipped(raw, max_range).to(device)
            target = batch.targets()
            if sums is None:
                sums = {name: _ErrorSums(target.shape[2]) for name in PREDICTORS}
            sums["planner"].add(model(batch.scans, batch.past_actions, batch.goal), target)
            sums["last_action"].add(batch.past_actions.unsqueeze(2).expand_as(target), target)
            sums["train_mean"].add(mean.expand_as(target), target)
    model.train(was_training)
    if sums is None:
        raise ValueError("evaluate needs at least one batch")
    return PlannerMetrics(
        sums["planner"].rows,
        np.asarray(train_mean, np.float64),
        {name: s.errors() for name, s in sums.items()},
    )
