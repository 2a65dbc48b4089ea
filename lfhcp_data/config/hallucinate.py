"""Parameters of the ``hallucinate`` stage: the network h_psi, its two-phase schedule and its losses.

Defaults are the paper's (docs/method.md section 4) and, where the paper is silent, the public code's
(``LfH/params.json`` and ``LfH/LfH_main.py`` of ``Saadmaghani/LfH-CP``). Every epoch count is in
epochs of ``batches_per_epoch`` optimiser steps.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from lfhcp_data.config.base import MAX_SEED, StrictModel
from lfhcp_data.config.decoder import DecoderConfig

PUBLIC_LOG_VARIANCE_MIN = math.log(1e-6)
"""The public code clamps log-variances below at log(EPS), EPS = 1e-6."""


class HallucinateConfig(StrictModel):
    """The network, the where/when schedule, the loss weights and the optimiser of h_psi."""

    # The network (docs/method.md section 4).
    n_obstacles: int = Field(
        10, ge=1, le=64, description="N: obstacles (autoregressive heads) per window (obstacles)."
    )
    obstacle_radius: float = Field(0.5, gt=0, le=10, description="Radius of every hallucinated circle (m).")
    encoder_channels: tuple[int, ...] = Field(
        (16, 32, 64),
        strict=False,
        min_length=1,
        max_length=8,
        description="Output channels of the Conv1d layers (channels).",
    )
    encoder_kernels: tuple[int, ...] = Field(
        (5, 5, 3),
        strict=False,
        min_length=1,
        max_length=8,
        description="Kernel size of each Conv1d layer (steps).",
    )
    encoder_stride: int = Field(2, ge=1, le=8, description="Stride of every Conv1d layer (steps).")
    log_variance_min: float = Field(
        PUBLIC_LOG_VARIANCE_MIN,
        ge=-50,
        le=0,
        description="Lower clamp of the predicted log-variance of a centre (log m^2; public code log 1e-6).",
    )

    # The schedule: phase 1 (where) then phase 2 (when).
    phase1_epochs: int = Field(
        1000, ge=0, le=1_000_000, description="Phase 1 (where): epochs with masks all ones (epochs)."
    )
    phase2_epochs: int = Field(
        1500, ge=0, le=1_000_000, description="Phase 2 (when): epochs learning the time logits (epochs)."
    )
    tau_start: float = Field(
        2048.0, gt=0, le=1e6, description="Gumbel-softmax temperature at the first epoch of phase 2."
    )
    tau_final: float = Field(
        0.1,
        gt=0,
        le=1e6,
        description="Temperature reached at the last soft epoch, kept for the straight-through hard epochs.",
    )
    tau_anneal_epochs: int = Field(
        1000,
        ge=0,
        le=1_000_000,
        description="Soft epochs at the start of phase 2, tau decaying exponentially from tau_start to tau_final; the rest of phase 2 uses hard one-hot masks (epochs).",
    )

    # The losses: reconstruction (weight 1) plus three weighted regularisers.
    prior: Literal["gaussian", "critical_distance"] = Field(
        "gaussian",
        description="gaussian: -log N(centre; plan mean, plan variance) (paper); critical_distance: the public LfH-CP code's pull of each obstacle to within the clearance of the plan where it is present.",
    )
    prior_variance_min: float = Field(
        1.0, gt=0, le=1e4, description="Lower clamp of the plan's per-axis position variance (m^2)."
    )
    prior_variance_scale: float = Field(2.0, gt=0, le=1e4, description="Factor on the clamped plan variance.")
    prior_weight: float = Field(0.3, ge=0, le=1e6, description="Weight of the prior at epoch 0.")
    prior_final_fraction: float = Field(
        0.3, ge=0, le=1, description="Share of prior_weight left after the annealing (fraction)."
    )
    prior_anneal_epochs: int = Field(
        750,
        ge=1,
        le=1_000_000,
        description="Epochs over which the prior weight falls linearly to its final share, counted from epoch 0 (epochs).",
    )
    plan_overlap_weight: float = Field(
        100.0, ge=0, le=1e9, description="Weight of the obstacle-plan overlap penalty once ramped in."
    )
    obstacle_overlap_weight: float = Field(
        0.0,
        ge=0,
        le=1e9,
        description="Weight of the obstacle-obstacle overlap penalty once ramped in (public code 0).",
    )
    overlap_ramp_epochs: int = Field(
        750,
        ge=1,
        le=1_000_000,
        description="Both overlap weights ramp linearly from 0 over this many epochs from the start of phase 2; 0 in phase 1 (epochs).",
    )

    # Optimisation.
    batch_size: int = Field(128, ge=1, le=65_536, description="Windows per optimiser step (windows).")
    batches_per_epoch: int = Field(
        10,
        ge=1,
        le=1_000_000,
        description="Optimiser steps per epoch, each on a fresh slice of a new shuffle (steps).",
    )
    learning_rate: float = Field(3e-4, gt=0, le=1, description="AdamW learning rate.")
    weight_decay: float = Field(3e-3, ge=0, le=1, description="AdamW weight decay.")
    flip_probability: float = Field(
        0.5,
        ge=0,
        le=1,
        description="Chance that a training window is mirrored (y -> -y, vy -> -vy) (probability).",
    )
    validation_fraction: float = Field(
        0.1, ge=0, lt=1, description="Share of windows held out of training for validation (fraction)."
    )
    validation_windows: int = Field(
        128,
        ge=1,
        le=1_000_000,
        description="Held-out windows evaluated every epoch, the same ones each time (windows).",
    )

    # Reproducibility, resume and report.
    seed: int = Field(
        0,
        ge=0,
        le=MAX_SEED,
        description="Seed of the initial weights, the split, the shuffles, the flips and the sampling.",
    )
    deterministic: bool = Field(
        True,
        description="Use torch's deterministic algorithms, so a resumed run ends with the same weights as an uninterrupted one.",
    )
    checkpoint_every: int = Field(25, ge=1, le=1_000_000, description="Epochs between checkpoints (epochs).")
    reconstruction_windows: int = Field(
        16,
        ge=0,
        le=10_000,
        description="Windows whose phase-1 and phase-2 reconstructions are saved for the report (windows).",
    )
    decoder: DecoderConfig = Field(
        default_factory=DecoderConfig, description="The decoder d the network is trained through."
    )

    @model_validator(mode="after")
    def _consistent(self) -> HallucinateConfig:
        if len(self.encoder_channels) != len(self.encoder_kernels):
            raise ValueError(
                f"encoder_channels ({len(self.encoder_channels)} layers) and encoder_kernels ({len(self.encoder_kernels)}) must have the same length"
            )
        if self.tau_final > self.tau_start:
            raise ValueError(f"tau_final ({self.tau_final}) must not exceed tau_start ({self.tau_start})")
        if self.tau_anneal_epochs > self.phase2_epochs:
            raise ValueError(
                f"tau_anneal_epochs ({self.tau_anneal_epochs}) must not exceed phase2_epochs ({self.phase2_epochs})"
            )
        if self.phase1_epochs + self.phase2_epochs == 0:
            raise ValueError("phase1_epochs + phase2_epochs must be at least 1")
        return self

    @property
    def total_epochs(self) -> int:
        """Epochs of both phases together."""
        return self.phase1_epochs + self.phase2_epochs
