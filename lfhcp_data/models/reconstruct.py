"""Reconstructions of plans by a trained network: draw obstacles, decode, score (no gradients).

Phase-1 reconstructions use the network at the end of phase 1 with every obstacle always present;
phase-2 ones use the final network with one-hot masks, each obstacle present only at its
critical time (the comparison of the paper's Fig. 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.kernels.decoder.decode import DecoderResult
from lfhcp_data.kernels.selection import reconstruction_error
from lfhcp_data.models.hallucinator import ONES, Hallucination, Hallucinator, MaskMode
from lfhcp_data.models.plans import Plans
from lfhcp_data.models.training import decode


@dataclass(frozen=True)
class Reconstruction:
    """B plans rebuilt from one draw: the obstacles, the decoded plans and the loss (B,) of each."""

    drawn: Hallucination
    decoded: DecoderResult
    loss: torch.Tensor


def critical_mask(config: HallucinateConfig) -> MaskMode:
    """One-hot masks drawn as in the final hard epochs of phase 2 (tau_final)."""
    return MaskMode("hard", config.tau_final)


def reconstruct(
    network: Hallucinator,
    plans: Plans,
    mode: MaskMode,
    config: HallucinateConfig,
    generator: torch.Generator | None,
) -> Reconstruction:
    """Draw obstacles for ``plans`` under ``mode`` from ``generator``, decode and score them."""
    with torch.no_grad():
        drawn = network(plans.encoder, mode, generator)
        decoded = decode(drawn, plans, config)
        loss = reconstruction_error(plans.plan_pos, plans.plan_vel, decoded.positions, decoded.velocities)
    return Reconstruction(drawn, decoded, loss)


def phase_reconstructions(
    phase1: Hallucinator,
    final: Hallucinator,
    plans: Plans,
    config: HallucinateConfig,
    generator: torch.Generator | None,
) -> tuple[Reconstruction, Reconstruction]:
    """The phase-1 (all present) and phase-2 (critical points only) reconstructions of ``plans``."""
    return (
        reconstruct(phase1, plans, ONES, config, generator),
        reconstruct(final, plans, critical_mask(config), config, generator),
    )
