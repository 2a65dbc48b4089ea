"""Test metrics and the two baselines, by hand and against brute force; a trained planner beats both."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.planner.batches import PlannerBatch
from lfhcp_data.planner.evaluation import evaluate, mean_target_action, target_step_weights


def test_target_step_weights_count_every_target_once_per_use():
    assert target_step_weights(1, 1).tolist() == [0] + [1] * 46  # items t = 1 .. 46, target cmd[t]
    weights = target_step_weights(5, 5)
    assert weights.sum() == 38 * 5 * 5 and weights[0] == 0 and weights[1] == 1 and weights[46] == 1
    assert weights[9] == 5 * 5  # a middle step: every (position, horizon) pair reaches it once


def test_mean_target_action_is_the_mean_over_every_items_targets(learnable: str):
    data = LfHCPDataset(learnable, "train", history=3, horizon=4)
    batch = PlannerBatch.from_loader(data.batch(np.arange(len(data))))
    brute = batch.targets().double().reshape(-1, 2).mean(0).numpy()
    assert np.allclose(mean_target_action(data), brute, rtol=0, atol=1e-6)


class Constant(torch.nn.Module):
    """Predicts ``value`` (2,) everywhere."""

    def __init__(self, value: list[float]):
        super().__init__()
        self.value = torch.tensor(value)

    def forward(self, scans: torch.Tensor, past_actions: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.value.expand(scans.shape[0], scans.shape[1], 2, 2)


def test_errors_of_planner_and_baselines_by_hand():
    # L = 2, N = 2; actions cmd = (0, 0), (1, 0), (3, 0), (6, 0): past (0, 1), future (3, 6) in v; omega 0.
    past = torch.tensor([[[0.0, 0.0], [1.0, 0.0]]])
    future = torch.tensor([[[3.0, 0.0], [6.0, 0.0]]])
    batch = PlannerBatch(torch.full((1, 2, 720), 9.0), past, torch.zeros(1, 2), future)
    metrics = evaluate(Constant([1.0, 0.5]), [batch], np.array([2.0, 0.0]), max_range=5.0)
    # targets in v: position 0 -> (1, 3), position 1 -> (3, 6)
    planner, last, mean = (metrics.errors[k] for k in ("planner", "last_action", "train_mean"))
    assert planner.mse[:, 0].tolist() == pytest.approx([(0 + 4) / 2, (4 + 25) / 2])
    assert planner.mse[:, 1].tolist() == pytest.approx([0.25, 0.25])
    assert last.mse[:, 0].tolist() == pytest.approx([(1 + 4) / 2, (9 + 25) / 2])  # repeats 0 then 1
    assert last.mse_last[:, 0].tolist() == pytest.approx([4, 25])
    assert mean.mse[:, 0].tolist() == pytest.approx([(1 + 1) / 2, (1 + 16) / 2])
    assert mean.loss == pytest.approx(((1 + 1) / 2 + (1 + 16) / 2) / 2)
    assert metrics.items == 1 and not metrics.beats_baselines()


def test_a_trained_planner_beats_both_baselines(trained):
    _, summary = trained
    errors = summary.metrics.errors
    assert summary.metrics.beats_baselines()
    assert errors["planner"].loss < 0.5 * min(errors["last_action"].loss, errors["train_mean"].loss)
    assert summary.metrics.items == len(LfHCPDataset(summary.datasets[0].url, "test"))
