"""The two-phase schedule: which masks and which loss weights each epoch uses.

Epochs count from 0. Phase 1 (where) is epochs 0 ... P1-1, masks all ones. Phase 2 (when) is
epochs P1 ... P1+P2-1; with e = epoch - P1 and A = ``tau_anneal_epochs``:

- e < A: soft Gumbel-softmax masks at tau(e) = tau_start (tau_final / tau_start)^(e / (A - 1)),
  exactly tau_start at e = 0 and tau_final at e = A - 1 (the paper: 2048 -> 0.1 exponentially
  over 1000 epochs);
- e >= A: hard one-hot masks (straight-through) at tau_final, the paper's last 500 epochs.

The public code's decay ``tau_final + (tau_start - tau_final) exp(-rate e)`` only approaches
tau_final (it is about 0.2 after its annealing steps) and so never switches to hard masks; the
paper's schedule is the one here.

Loss weights, from the public code's ``anneal_regularization_lambdas`` and
``anneal_repulsion_lambdas``: the prior weight is w (c (1 - f) + f), c = clip(1 - epoch / S, 0, 1),
from 0.3 falling linearly to 30 % of it over S = 750 epochs counted from epoch 0; both overlap
weights are 0 in phase 1 and w clip((e + 1) / R, 0, 1) in phase 2, ramping in over R = 750 epochs.
"""

from __future__ import annotations

from dataclasses import dataclass

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.models.hallucinator import ONES, MaskMode
from lfhcp_data.models.losses import LossWeights


@dataclass(frozen=True)
class EpochPlan:
    """What one epoch trains with: its phase (1 or 2), the masks and the loss weights."""

    epoch: int
    phase: int
    mask: MaskMode
    weights: LossWeights

    @property
    def tau(self) -> float | None:
        """The Gumbel-softmax temperature (None in phase 1)."""
        return None if self.mask.kind == "ones" else self.mask.tau

    @property
    def hard(self) -> bool:
        """Whether the masks are one-hot (the last epochs of phase 2)."""
        return self.mask.kind == "hard"


def gumbel_tau(epoch_in_phase2: int, config: HallucinateConfig) -> float:
    """The temperature of a phase-2 epoch; tau_final from the first hard epoch on."""
    soft = config.tau_anneal_epochs
    if epoch_in_phase2 >= soft:
        return config.tau_final
    fraction = epoch_in_phase2 / (soft - 1) if soft > 1 else 1.0
    return config.tau_start * (config.tau_final / config.tau_start) ** fraction


def prior_weight(epoch: int, config: HallucinateConfig) -> float:
    """The prior's weight at ``epoch``: prior_weight annealed linearly to its final share."""
    remaining = min(max(1.0 - epoch / config.prior_anneal_epochs, 0.0), 1.0)
    final = config.prior_final_fraction
    return config.prior_weight * (remaining * (1.0 - final) + final)


def overlap_ramp(epoch: int, config: HallucinateConfig) -> float:
    """The share (0 ... 1) of both overlap weights at ``epoch``: 0 in phase 1, then ramping in."""
    if epoch < config.phase1_epochs:
        return 0.0
    return min((epoch - config.phase1_epochs + 1.0) / config.overlap_ramp_epochs, 1.0)


def epoch_plan(epoch: int, config: HallucinateConfig) -> EpochPlan:
    """The plan of ``epoch`` (0 ... total_epochs - 1)."""
    if not 0 <= epoch < config.total_epochs:
        raise ValueError(f"epoch {epoch} is outside the schedule's 0 ... {config.total_epochs - 1}")
    ramp = overlap_ramp(epoch, config)
    weights = LossWeights(
        prior_weight(epoch, config), ramp * config.obstacle_overlap_weight, ramp * config.plan_overlap_weight
    )
    if epoch < config.phase1_epochs:
        return EpochPlan(epoch, 1, ONES, weights)
    in_phase2 = epoch - config.phase1_epochs
    tau = gumbel_tau(in_phase2, config)
    return EpochPlan(
        epoch,
        2,
        MaskMode("soft", tau) if in_phase2 < config.tau_anneal_epochs else MaskMode("hard", tau),
        weights,
    )
