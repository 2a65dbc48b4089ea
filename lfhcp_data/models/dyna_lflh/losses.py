"""The training loss of Dyna-LfLH's h_psi: LfH-CP's terms (``models.losses``) over moving obstacles.

Every obstacle is present at every reference time. Each term that LfH-CP weights by a mask is
taken with the obstacle's rolled-out centre c(t) = loc + vel (t - t0) weighted by w(t): under
``regularise_at = "t0"`` w is one-hot at t0 (the public stage-3 loss: loc, which is c(t0), with
the one-hot time index), under ``every_time`` all ones:

- recon: the public reconstruction loss through the decoder (``kernels.selection.reconstruction_error``);
- prior: ``gaussian`` on loc (the paper's -log N of ``models.losses.gaussian_prior``; the public
  code regularises the un-rolled loc in stage 3 too, ``LfH/LfH_main.py:231-233``), or
  ``critical_distance``: sum over obstacles and reference times of (max(0, |c(t) - q_t| - r - clearance) w(t))^2;
- obstacle_overlap: sum over ordered pairs i != j and reference times of (max(0, 2 r - |c_i(t) - c_j(t)|) w(t))^2;
- plan_overlap: sum over obstacles and reference times of (max(0, clearance - (|q_t - c(t)| - r)) w(t))^2;
- velocity_prior: -log N(vel; 0, std^2) summed over obstacles (public code: none; weight 0 by default).

All per window, averaged over the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.kernels.decoder.decode import DecoderResult
from lfhcp_data.kernels.selection import reconstruction_error
from lfhcp_data.models.dyna_lflh.network import MotionDraw
from lfhcp_data.models.losses import LossTerms, LossWeights, gaussian_prior
from lfhcp_data.models.plans import Plans

_TINY = 1e-12
"""Floor under squared distances before the square root, so no gradient is NaN at 0."""


@dataclass(frozen=True)
class MotionLossTerms(LossTerms):
    """LfH-CP's four terms plus the velocity prior and its weight (constant over the epochs)."""

    velocity_prior: torch.Tensor
    velocity_prior_weight: float

    def total(self, weights: LossWeights) -> torch.Tensor:
        """The loss that is minimised."""
        return super().total(weights) + self.velocity_prior_weight * self.velocity_prior


def _distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """|a - b| over the last axis (size 2), broadcast, with a finite gradient everywhere."""
    return torch.sqrt(torch.clamp(((a - b) ** 2).sum(dim=-1), min=_TINY))


def moving_plan_gap(positions: torch.Tensor, reference_pts: torch.Tensor, radius: float) -> torch.Tensor:
    """Surface distance (B, N, 34) m of obstacles at positions (B, N, 34, 2) to reference_pts (B, 34, 2)."""
    return _distance(positions, reference_pts[:, None]) - radius


def moving_obstacle_overlap(positions: torch.Tensor, radius: float, times: torch.Tensor) -> torch.Tensor:
    """Overlap of distinct obstacles at the same reference time, positions (B, N, 34, 2), weighted by
    times (34,); per window."""
    n = positions.shape[1]
    gap = _distance(positions[:, :, None], positions[:, None])  # (B, N, N, 34)
    distinct = ~torch.eye(n, dtype=torch.bool, device=positions.device)[None, :, :, None]
    return (((torch.relu(2 * radius - gap) * times) ** 2) * distinct).sum(dim=(1, 2, 3)).mean()


def regularised_times(config: DynaLfLHConfig, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """w (34,): one-hot at t0 under ``regularise_at = "t0"``, else ones."""
    if config.regularise_at == "every_time":
        return torch.ones(N_CONTROL, dtype=dtype, device=device)
    return F.one_hot(torch.tensor(config.t0_index, device=device), N_CONTROL).to(dtype)


def velocity_prior(velocities: torch.Tensor, std: float) -> torch.Tensor:
    """-log N(velocities (B, N, 2); 0, std^2 per axis), summed over obstacles, per window."""
    log_density = -0.5 * ((velocities / std) ** 2 + math.log(2 * math.pi * std**2)).sum(dim=-1)
    return -log_density.sum(dim=1).mean()


def motion_loss_terms(
    plans: Plans,
    drawn: MotionDraw,
    positions: torch.Tensor,
    decoded: DecoderResult,
    config: DynaLfLHConfig,
) -> MotionLossTerms:
    """Every term for a batch: plans (B windows), the draw, its rolled-out positions (B, N, 34, 2)
    and their decoding."""
    radius, clearance = config.obstacle_radius, config.decoder.clearance
    recon = reconstruction_error(plans.plan_pos, plans.plan_vel, decoded.positions, decoded.velocities).mean()
    gap = moving_plan_gap(positions, plans.reference_pts, radius)
    times = regularised_times(config, positions.dtype, positions.device)
    if config.prior == "gaussian":
        prior = gaussian_prior(
            drawn.centres, plans.plan_pos, config.prior_variance_min, config.prior_variance_scale
        )
    else:
        prior = (torch.relu((gap - clearance) * times) ** 2).sum(dim=(1, 2)).mean()
    return MotionLossTerms(
        recon=recon,
        prior=prior,
        obstacle_overlap=moving_obstacle_overlap(positions, radius, times),
        plan_overlap=(torch.relu((clearance - gap) * times) ** 2).sum(dim=(1, 2)).mean(),
        velocity_prior=velocity_prior(drawn.velocities, config.velocity_prior_std),
        velocity_prior_weight=config.velocity_prior_weight,
    )
