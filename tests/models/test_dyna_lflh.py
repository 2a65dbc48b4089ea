"""Dyna-LfLH's h_psi: the rollout loc + vel (t - t0), static and moving draws, gradients through the
decoder with moving obstacles against finite differences, and the loss's time weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.kernels.bspline import N_CONTROL, reference_times
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.models.dyna_lflh.losses import moving_plan_gap, regularised_times, velocity_prior
from lfhcp_data.models.dyna_lflh.network import MotionHallucinator, reference_time_axis, rollout
from lfhcp_data.models.dyna_lflh.training import rolled_out


def config(**values) -> DynaLfLHConfig:
    return DynaLfLHConfig(method="dyna-lflh", n_obstacles=3, **values)


def test_rollout_is_loc_plus_vel_times_t_minus_t0():
    loc = torch.tensor([[[1.0, 2.0], [-0.5, 0.0]]])  # (1, 2, 2)
    vel = torch.tensor([[[0.5, -1.0], [0.0, 2.0]]])
    times = torch.tensor([-0.15, 0.0, 0.15, 0.3])
    out = rollout(loc, vel, times, t0=0.15)
    assert out.shape == (1, 2, 4, 2)
    # obstacle 0 at t = -0.15: (1, 2) + (0.5, -1) * (-0.3) = (0.85, 2.3); at t0 it is loc itself
    assert torch.allclose(out[0, 0, 0], torch.tensor([0.85, 2.3]))
    assert torch.allclose(out[0, :, 2], loc[0])
    assert torch.allclose(out[0, 1, 3], torch.tensor([-0.5, 0.3]))


def test_the_reference_time_axis_is_the_bspline_one_and_t0_index_1_is_the_plan_start():
    axis = reference_time_axis(0.15, torch.float64, torch.device("cpu"))
    assert np.allclose(axis.numpy(), reference_times(0.15)) and axis[1] == 0
    cfg = config()
    net = MotionHallucinator.from_config(cfg, seed=0)
    drawn = net(torch.randn(2, 249, 4, generator=torch.Generator().manual_seed(0)), True)
    positions = rolled_out(drawn, cfg)
    assert positions.shape == (2, 3, N_CONTROL, 2)
    assert torch.allclose(positions[:, :, 1], drawn.centres)  # at t = 0 s the obstacle is at loc
    t = axis.to(torch.float32)[None, None, :, None]
    assert torch.allclose(positions, drawn.centres[:, :, None] + drawn.velocities[:, :, None] * t, atol=1e-6)


def test_a_static_draw_has_zero_velocity_and_a_moving_one_samples_it():
    net = MotionHallucinator.from_config(config(), seed=1)
    windows = torch.randn(4, 249, 4, generator=torch.Generator().manual_seed(1))
    static = net(windows, False, torch.Generator().manual_seed(2))
    moving = net(windows, True, torch.Generator().manual_seed(2))
    assert torch.equal(static.velocities, torch.zeros(4, 3, 2))
    assert moving.velocities.abs().sum() > 0 and moving.velocities.shape == (4, 3, 2)
    # the first head reads only the features, so its location distribution is the same in both
    assert torch.equal(static.mu[:, 0], moving.mu[:, 0])
    assert (moving.log_var >= net.log_variance_min).all() and (
        moving.vel_log_var >= net.log_variance_min
    ).all()


def test_the_same_seed_gives_the_same_network_and_draw():
    a, b = (MotionHallucinator.from_config(config(), seed=5) for _ in range(2))
    windows = torch.ones(1, 249, 4)
    da, db = (
        a(windows, True, torch.Generator().manual_seed(3)),
        b(windows, True, torch.Generator().manual_seed(3)),
    )
    assert torch.equal(da.centres, db.centres) and torch.equal(da.velocities, db.velocities)


def _plan_loss(loc: torch.Tensor, vel: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    times = reference_time_axis(0.15, torch.float64, torch.device("cpu"))
    positions = rollout(loc, vel, times, float(times[1]))
    presence = torch.ones(positions.shape[:3], dtype=torch.float64)
    result = solve(reference, positions, 0.5, presence)
    target = torch.linspace(0, 1, result.positions.shape[1], dtype=torch.float64)[None, :, None]
    return ((result.positions - target) ** 2).sum()


def test_gradients_through_the_decoder_with_moving_obstacles_match_finite_differences():
    # a straight 4.8 m line along x and an obstacle crossing it from below while it passes
    reference = torch.zeros(1, N_CONTROL, 2, dtype=torch.float64)
    reference[0, :, 0] = torch.linspace(0, 4.8, N_CONTROL, dtype=torch.float64)
    loc = torch.tensor([[[2.0, -0.9], [3.5, 0.8]]], dtype=torch.float64, requires_grad=True)
    vel = torch.tensor([[[0.1, 0.25], [-0.2, -0.1]]], dtype=torch.float64, requires_grad=True)
    loss = _plan_loss(loc, vel, reference)
    grad_loc, grad_vel = torch.autograd.grad(loss, (loc, vel))
    assert grad_loc.abs().max() > 1e-3 and grad_vel.abs().max() > 1e-3  # the obstacles bend the plan
    step = 1e-6
    for tensor, grad in ((loc, grad_loc), (vel, grad_vel)):
        for index in np.ndindex(*tensor.shape):
            plus, minus = tensor.detach().clone(), tensor.detach().clone()
            plus[index] += step
            minus[index] -= step
            args = {"loc": loc.detach(), "vel": vel.detach()}
            name = "loc" if tensor is loc else "vel"
            with torch.no_grad():
                up = _plan_loss(**{**args, name: plus}, reference=reference)
                down = _plan_loss(**{**args, name: minus}, reference=reference)
            numeric = float((up - down) / (2 * step))
            assert grad[index].item() == pytest.approx(numeric, rel=1e-4, abs=1e-6), (name, index)


def test_the_regularisers_see_t0_only_or_every_time():
    t0 = regularised_times(config(t0_index=4), torch.float32, torch.device("cpu"))
    assert t0.sum() == 1 and t0[4] == 1
    every = regularised_times(config(regularise_at="every_time"), torch.float32, torch.device("cpu"))
    assert torch.equal(every, torch.ones(N_CONTROL))


def test_the_plan_gap_and_the_velocity_prior_by_hand():
    reference = torch.zeros(1, N_CONTROL, 2)
    positions = torch.zeros(1, 1, N_CONTROL, 2)
    positions[..., 1] = 2.0  # 2 m off every reference point
    assert torch.allclose(moving_plan_gap(positions, reference, 0.5), torch.full((1, 1, N_CONTROL), 1.5))
    # -log N(v; 0, 1) of v = (1, 0) per axis: 0.5 (1 + 0) + log(2 pi)
    value = velocity_prior(torch.tensor([[[1.0, 0.0]]]), 1.0)
    assert value.item() == pytest.approx(0.5 + np.log(2 * np.pi))
