"""The training loss of h_psi, term by term (docs/method.md section 4; public code ``Hallucination.loss``).

total = recon + w_prior * prior + w_obstacle * obstacle_overlap + w_plan * plan_overlap, with

- recon: the public code's reconstruction loss through the decoder, positions and velocities
  (``kernels.selection.reconstruction_error``), averaged over the batch;
- prior (``gaussian``, the paper's): -log N(centre; mu_p, var_p) summed over obstacles, averaged
  over the batch, with mu_p the mean of the plan's 233 positions per axis and var_p their
  (unbiased) variance clamped below at 1.0 m^2 and scaled by 2.0. (The public code fits the prior
  to the 249-step encoder window, a few steps wider.) The ``critical_distance`` option is the
  public LfH-CP code's replacement: sum of max(0, (|c - q_t| - r - clearance) m_t)^2 over
  obstacles and reference points, per window;
- obstacle_overlap: sum over ordered pairs i != j of max(0, 2 r - |c_i - c_j|)^2 times
  sum_t k_i(t) k_j(t), the co-occurrence of their samples k (ones in phase 1, as in the public
  code, so a pair present throughout weighs 34), per window;
- plan_overlap: sum over obstacles and reference points of max(0, (clearance - (|q_t - c| - r))
  m_t)^2, per window: an obstacle must stay the decoder's clearance away from the plan wherever
  it is present.

The weights come from ``schedule``; the terms are returned unweighted so each can be logged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.kernels.decoder.decode import DecoderResult
from lfhcp_data.kernels.selection import reconstruction_error
from lfhcp_data.models.hallucinator import Hallucination
from lfhcp_data.models.plans import Plans

_TINY = 1e-12
"""Floor under squared distances before the square root, so no gradient is NaN at 0."""


@dataclass(frozen=True)
class LossWeights:
    """The weights of the three regularisers at one epoch."""

    prior: float
    obstacle_overlap: float
    plan_overlap: float


@dataclass(frozen=True)
class LossTerms:
    """The unweighted terms of one batch, each a scalar tensor."""

    recon: torch.Tensor
    prior: torch.Tensor
    obstacle_overlap: torch.Tensor
    plan_overlap: torch.Tensor

    def total(self, weights: LossWeights) -> torch.Tensor:
        """The loss that is minimised."""
        return (
            self.recon
            + weights.prior * self.prior
            + weights.obstacle_overlap * self.obstacle_overlap
            + weights.plan_overlap * self.plan_overlap
        )


def _distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """|a - b| over the last axis (size 2), broadcast, with a finite gradient everywhere."""
    return torch.sqrt(torch.clamp(((a - b) ** 2).sum(dim=-1), min=_TINY))


def gaussian_prior(
    centres: torch.Tensor, plan_pos: torch.Tensor, variance_min: float, variance_scale: float
) -> torch.Tensor:
    """-log N(centres (B, N, 2); plan mean, clamped and scaled plan variance), per window (scalar)."""
    mean = plan_pos.mean(dim=1, keepdim=True)  # (B, 1, 2)
    variance = plan_pos.var(dim=1, keepdim=True).clamp(min=variance_min) * variance_scale
    log_density = -0.5 * (
        ((centres - mean) ** 2) / variance + torch.log(variance) + math.log(2 * math.pi)
    ).sum(dim=-1)
    return -log_density.sum(dim=1).mean()


def critical_distance_prior(
    centres: torch.Tensor,
    reference_pts: torch.Tensor,
    presence: torch.Tensor,
    radius: float,
    clearance: float,
) -> torch.Tensor:
    """The public LfH-CP code's prior: pull each obstacle to within the clearance where present.

    centres (B, N, 2), reference_pts (B, 34, 2), presence (B, N, 34); per window (scalar).
    """
    gap = _distance(reference_pts[:, None], centres[:, :, None]) - radius  # (B, N, 34)
    return (torch.relu((gap - clearance) * presence) ** 2).sum(dim=(1, 2)).mean()


def obstacle_overlap(centres: torch.Tensor, weights: torch.Tensor, radius: float) -> torch.Tensor:
    """Overlap of distinct obstacles weighted by co-occurrence; centres (B, N, 2), weights (B, N, 34)."""
    n = centres.shape[1]
    overlap = torch.relu(2 * radius - _distance(centres[:, :, None], centres[:, None]))  # (B, N, N)
    together = weights @ weights.transpose(1, 2)  # (B, N, N)
    distinct = ~torch.eye(n, dtype=torch.bool, device=centres.device)
    return ((overlap**2) * together * distinct).sum(dim=(1, 2)).mean()


def plan_overlap(
    centres: torch.Tensor,
    reference_pts: torch.Tensor,
    presence: torch.Tensor,
    radius: float,
    clearance: float,
) -> torch.Tensor:
    """Obstacles within the clearance of the reference points where present, per window (scalar).

    centres (B, N, 2), reference_pts (B, 34, 2), presence (B, N, 34).
    """
    gap = _distance(reference_pts[:, None], centres[:, :, None]) - radius  # (B, N, 34)
    return (torch.relu((clearance - gap) * presence) ** 2).sum(dim=(1, 2)).mean()


def loss_terms(
    plans: Plans, drawn: Hallucination, decoded: DecoderResult, config: HallucinateConfig
) -> LossTerms:
    """Every term for a batch: plans (B windows), the obstacles drawn for them and their decoding."""
    radius, clearance = config.obstacle_radius, config.decoder.clearance
    recon = reconstruction_error(plans.plan_pos, plans.plan_vel, decoded.positions, decoded.velocities).mean()
    if config.prior == "gaussian":
        prior = gaussian_prior(
            drawn.centres, plans.plan_pos, config.prior_variance_min, config.prior_variance_scale
        )
    else:
        prior = critical_distance_prior(drawn.centres, plans.reference_pts, drawn.presence, radius, clearance)
    return LossTerms(
        recon=recon,
        prior=prior,
        obstacle_overlap=obstacle_overlap(drawn.centres, drawn.weights, radius),
        plan_overlap=plan_overlap(drawn.centres, plans.reference_pts, drawn.presence, radius, clearance),
    )
