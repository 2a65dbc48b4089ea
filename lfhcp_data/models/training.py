"""The training loop of h_psi: two phases, AdamW, y-flips, validation, and exact resume.

Each epoch draws a fresh shuffle of the training windows and takes ``batches_per_epoch`` slices
of ``batch_size`` from it (fewer when the set is small), as the public code's DataLoader loop
does. Every window of a batch is mirrored with probability ``flip_probability``. After the
optimiser steps, the same held-out windows are decoded once without gradients under the epoch's
masks and fixed noise, giving ``val_recon_loss``.

Every random draw comes from two generators seeded from ``config.seed`` (data: shuffles and
flips; sample: reparameterisation and Gumbel noise); the initial weights are torch's defaults
after ``torch.manual_seed(seed)``. A checkpoint every ``checkpoint_every`` epochs holds the weights, the
optimiser, the next epoch, the phase-1 weights, the log and both generator states, so resuming
from it and training on gives the weights an uninterrupted run gives (deterministic mode, same
device and thread count).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.kernels.decoder.decode import DecoderResult, solve
from lfhcp_data.models.checkpoint import TrainingState, load_checkpoint, save_checkpoint
from lfhcp_data.models.determinism import deterministic_algorithms
from lfhcp_data.models.hallucinator import Hallucination, Hallucinator, MaskMode
from lfhcp_data.models.losses import LossTerms, loss_terms
from lfhcp_data.models.plans import Plans
from lfhcp_data.models.schedule import EpochPlan, epoch_plan
from lfhcp_data.store.location import StorePath

LOSS_COLUMNS = ("recon_loss", "prior_loss", "obstacle_overlap_loss", "plan_overlap_loss", "total_loss")
"""The per-epoch means of the unweighted terms and of the weighted total, as logged."""

EpochCallback = Callable[[dict[str, float | int | bool]], None]


@dataclass(frozen=True)
class TrainingResult:
    """A finished run: the final network, the phase-1 weights and one log row per epoch."""

    model: Hallucinator
    phase1_state: dict[str, torch.Tensor]
    log: list[dict[str, float | int]]


def split_windows(n_windows: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded split of window indices into (training, validation), both sorted int64.

    At least one window trains; validation gets round(fraction * n) windows, at least one when
    fraction > 0 and there are two windows or more.
    """
    if n_windows < 1:
        raise ValueError("training needs at least one window")
    n_val = round(fraction * n_windows)
    if fraction > 0 and n_windows >= 2:
        n_val = max(n_val, 1)
    n_val = min(n_val, n_windows - 1)
    order = np.random.default_rng(seed).permutation(n_windows)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def decode(drawn: Hallucination, plans: Plans, config: HallucinateConfig) -> DecoderResult:
    """The plans the decoder makes from the drawn obstacles (radius ``config.obstacle_radius``)."""
    return solve(
        plans.reference_pts, drawn.centres, config.obstacle_radius, drawn.presence, config.decoder.params()
    )


def _generators(seed: int, device: torch.device) -> dict[str, torch.Generator]:
    return {
        "data": torch.Generator().manual_seed(seed),
        "sample": torch.Generator(device=device).manual_seed(seed + 1),
    }


class Trainer:
    """Trains one network on ``plans`` (all windows, on the training device) under ``config``.

    ``train_index`` and ``val_index`` (int64 arrays) name the training windows and the held-out
    windows evaluated every epoch. With a ``checkpoint`` path, an existing checkpoint there is
    resumed and new ones are written there.
    """

    def __init__(
        self,
        config: HallucinateConfig,
        plans: Plans,
        device: torch.device,
        checkpoint: StorePath | None = None,
    ):
        self.config, self.plans, self.device, self.checkpoint = config, plans, device, checkpoint
        self.train_index, held_out = split_windows(len(plans), config.validation_fraction, config.seed)
        self.val_index = held_out[: config.validation_windows]
        self.val_plans = plans.take(torch.as_tensor(self.val_index))
        self.model = Hallucinator.from_config(config, config.seed).to(device)
        self.optimizer = torch.optim.AdamW(  # fused: one kernel for all parameters, not one per tensor
            self.model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay, fused=True
        )
        self.generators = _generators(config.seed, device)
        self.next_epoch = 0
        self.phase1_state: dict[str, torch.Tensor] | None = None
        self.log: list[dict[str, Any]] = []
        state = load_checkpoint(checkpoint) if checkpoint is not None else None
        if state is not None:
            self._restore(state)

    def _restore(self, state: TrainingState) -> None:
        self.model.load_state_dict(state.model)
        self.optimizer.load_state_dict(state.optimizer)
        for name, generator in self.generators.items():
            generator.set_state(state.rng[name])
        self.next_epoch, self.phase1_state, self.log = state.next_epoch, state.phase1_model, list(state.log)

    def _save(self) -> None:
        if self.checkpoint is None:
            return
        save_checkpoint(
            self.checkpoint,
            TrainingState(
                next_epoch=self.next_epoch,
                model=self.model.state_dict(),
                optimizer=self.optimizer.state_dict(),
                phase1_model=self.phase1_state,
                log=self.log,
                rng={name: generator.get_state() for name, generator in self.generators.items()},
            ),
        )

    def batches(self) -> Iterator[Plans]:
        """One epoch's training batches (drawing the shuffle and the flips), each already flipped."""
        data = self.generators["data"]
        order = torch.randperm(len(self.train_index), generator=data)
        train = torch.as_tensor(self.train_index)
        size = self.config.batch_size
        for start in range(0, min(len(order), size * self.config.batches_per_epoch), size):
            index = train[order[start : start + size]]
            flip = torch.rand(len(index), generator=data) < self.config.flip_probability
            yield self.plans.take(index).flipped(flip)

    def step(self, batch: Plans, plan: EpochPlan) -> tuple[dict[str, float], int]:
        """One optimiser step on ``batch`` under ``plan``: the logged values and the decoder's fallbacks."""
        drawn = self.model(batch.encoder, plan.mask, self.generators["sample"])
        decoded = decode(drawn, batch, self.config)
        terms: LossTerms = loss_terms(batch, drawn, decoded, self.config)
        total = terms.total(plan.weights)
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        self.optimizer.step()
        values = (terms.recon, terms.prior, terms.obstacle_overlap, terms.plan_overlap, total)
        return {key: value.item() for key, value in zip(LOSS_COLUMNS, values)}, decoded.fallbacks

    def validate(self, mask: MaskMode) -> float:
        """Mean reconstruction loss of the held-out windows, with noise fixed across epochs."""
        if len(self.val_plans) == 0:
            return float("nan")
        generator = torch.Generator(device=self.device).manual_seed(self.config.seed + 2)
        self.model.eval()
        with torch.no_grad():
            drawn = self.model(self.val_plans.encoder, mask, generator)
            decoded = decode(drawn, self.val_plans, self.config)
            terms = loss_terms(self.val_plans, drawn, decoded, self.config)
        self.model.train()
        return float(terms.recon)

    def _epoch(self, epoch: int) -> dict[str, float | int]:
        plan = epoch_plan(epoch, self.config)
        start = time.perf_counter()
        sums = dict.fromkeys(LOSS_COLUMNS, 0.0)
        steps = fallbacks = 0
        self.model.train()
        for batch in self.batches():
            values, failed = self.step(batch, plan)
            for key, value in values.items():
                sums[key] += value
            steps += 1
            fallbacks += failed
        return {
            "epoch": epoch,
            "phase": plan.phase,
            "tau": float("nan") if plan.tau is None else plan.tau,
            "hard": plan.hard,
            **{key: value / steps for key, value in sums.items()},
            "val_recon_loss": self.validate(plan.mask),
            "prior_weight": plan.weights.prior,
            "obstacle_overlap_weight": plan.weights.obstacle_overlap,
            "plan_overlap_weight": plan.weights.plan_overlap,
            "lr": self.optimizer.param_groups[0]["lr"],
            "steps": steps,
            "decoder_fallbacks": fallbacks,
            "wall_time_s": time.perf_counter() - start,
        }

    def run(self, on_epoch: EpochCallback | None = None) -> TrainingResult:
        """Train from ``next_epoch`` to the end of the schedule, checkpointing every
        ``checkpoint_every`` epochs and after the last; ``on_epoch`` gets each finished row."""
        end = self.config.total_epochs
        with deterministic_algorithms(self.config.deterministic):
            if self.config.phase1_epochs == 0 and self.phase1_state is None:
                self.phase1_state = copy.deepcopy(self.model.state_dict())
            while self.next_epoch < end:
                row = self._epoch(self.next_epoch)
                self.log.append(row)
                self.next_epoch += 1
                if self.next_epoch == self.config.phase1_epochs:
                    self.phase1_state = copy.deepcopy(self.model.state_dict())
                if self.next_epoch % self.config.checkpoint_every == 0 or self.next_epoch == end:
                    self._save()
                if on_epoch is not None:
                    on_epoch(row)
        if self.phase1_state is None:  # phase 1 ends at or before the last epoch, so this cannot happen
            raise RuntimeError("training ended without a phase-1 model")
        return TrainingResult(self.model, self.phase1_state, self.log)
