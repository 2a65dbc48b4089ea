"""Each loss term against a hand computation."""

from __future__ import annotations

import math

import pytest
import torch

from lfhcp_data.kernels.selection import reconstruction_error
from lfhcp_data.models.losses import LossTerms, LossWeights, gaussian_prior, obstacle_overlap, plan_overlap


def test_reconstruction_error_is_the_public_sum_over_steps_mean_over_axes():
    plan_pos, plan_vel = torch.zeros(2, 233, 2), torch.zeros(2, 233, 2)
    pos = plan_pos.clone()
    pos[0, :, 0] = 0.1  # x off by 0.1 m at every step
    vel = plan_vel.clone()
    vel[1, 5, 1] = 2.0  # one velocity off by 2 m/s
    error = reconstruction_error(plan_pos, plan_vel, pos, vel)
    assert error.tolist() == pytest.approx([233 * 0.01 / 2, 4.0 / 2])


def test_gaussian_prior_is_the_negative_log_density_of_the_fitted_normal():
    plan = torch.stack([torch.linspace(0, 4, 233), torch.zeros(233)], dim=-1)[None]  # (1, 233, 2)
    centres = torch.tensor([[[1.0, 0.5], [3.0, -1.0]]])
    var_x = max(float(plan[0, :, 0].var()), 1.0) * 2.0  # x varies by more than 1 m^2 ...
    var_y = 1.0 * 2.0  # ... y not at all: clamped to 1, then scaled by 2
    normal = torch.distributions.Normal(torch.tensor([2.0, 0.0]), torch.tensor([var_x, var_y]).sqrt())
    expected = -normal.log_prob(centres[0]).sum()
    assert float(gaussian_prior(centres, plan, 1.0, 2.0)) == pytest.approx(float(expected), rel=1e-5)


def test_plan_overlap_counts_only_where_present_and_inside_the_clearance():
    reference = torch.zeros(1, 34, 2)
    reference[0, :, 0] = torch.arange(34) * 0.15
    centres = torch.tensor([[[1.5, 0.6], [1.5, 5.0]]])  # 0.6 m from the path, then far away
    presence = torch.zeros(1, 2, 34)
    presence[0, :, 10] = 1.0  # the reference point (1.5, 0) at index 10
    # surface 0.1 m from the point: 0.3 m inside the 0.4 m clearance
    assert float(plan_overlap(centres, reference, presence, 0.5, 0.4)) == pytest.approx(0.09, rel=1e-5)
    presence[0, 0, 10] = 0.5  # a half-present obstacle weighs (0.5 x 0.3)^2
    assert float(plan_overlap(centres, reference, presence, 0.5, 0.4)) == pytest.approx(0.0225, rel=1e-5)


def test_obstacle_overlap_is_weighted_by_co_occurrence():
    centres = torch.tensor([[[0.0, 0.0], [0.6, 0.0], [5.0, 5.0]]])  # 0.4 m of overlap between 0 and 1
    together = torch.zeros(1, 3, 34)
    together[0, :, 7] = 1.0
    # ordered pairs (0, 1) and (1, 0): 2 x 0.4^2
    assert float(obstacle_overlap(centres, together, 0.5)) == pytest.approx(0.32, rel=1e-5)
    apart = torch.zeros(1, 3, 34)
    apart[0, 0, 3], apart[0, 1, 20], apart[0, 2, 3] = 1.0, 1.0, 1.0
    assert float(obstacle_overlap(centres, apart, 0.5)) == 0.0  # never present at the same time
    ones = torch.ones(1, 3, 34)
    assert float(obstacle_overlap(centres, ones, 0.5)) == pytest.approx(0.32 * 34, rel=1e-5)  # phase 1


def test_overlap_gradients_are_finite_for_coincident_centres():
    centres = torch.zeros(1, 2, 2, requires_grad=True)
    reference = torch.zeros(1, 34, 2)
    loss = obstacle_overlap(centres, torch.ones(1, 2, 34), 0.5) + plan_overlap(
        centres, reference, torch.ones(1, 2, 34), 0.5, 0.4
    )
    loss.backward()
    assert bool(torch.isfinite(centres.grad).all())


def test_total_weights_each_term():
    terms = LossTerms(*(torch.tensor(v) for v in (1.0, 2.0, 3.0, 4.0)))
    assert float(terms.total(LossWeights(0.5, 0.0, 10.0))) == pytest.approx(1 + 1 + 0 + 40)
    assert math.isclose(float(terms.total(LossWeights(0.0, 0.0, 0.0))), 1.0)
