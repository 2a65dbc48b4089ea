"""Training Dyna-LfLH's h_psi: LfH-CP's loop (``models.training.Trainer``) with moving obstacles.

The loop, the batches, the y-flips, AdamW, validation, checkpoints and exact resume are LfH-CP's.
What differs: the network (``MotionHallucinator``); phase 1 draws static obstacles (velocity 0)
and phase 2 moving ones, each decoded with masks of ones at its rolled-out centres
(B, N, 34, 2) = loc + vel (t - t0), so there is no critical time and no Gumbel mask
(``LfH/model.py:389-392``); the loss is ``motion_loss_terms``. The loss weights follow LfH-CP's
schedule (``models.schedule``): the prior annealed from epoch 0, the overlaps ramping in from
the first epoch of phase 2 (the public code ramps them only during its stage 2,
``LfH/LfH_main.py:212-217``). The log's tau is null and hard false throughout.
"""

from __future__ import annotations

import torch

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.kernels.decoder.decode import DecoderResult, solve
from lfhcp_data.models.checkpoint import load_checkpoint
from lfhcp_data.models.dyna_lflh.losses import MotionLossTerms, motion_loss_terms
from lfhcp_data.models.dyna_lflh.network import MotionDraw, MotionHallucinator, reference_time_axis, rollout
from lfhcp_data.models.hallucinator import MaskMode
from lfhcp_data.models.plans import Plans
from lfhcp_data.models.schedule import EpochPlan
from lfhcp_data.models.training import LOSS_COLUMNS, Trainer
from lfhcp_data.store.location import StorePath


def rolled_out(drawn: MotionDraw, config: DynaLfLHConfig) -> torch.Tensor:
    """The drawn obstacles' centres (B, N, 34, 2) m at the 34 reference times."""
    times = reference_time_axis(config.decoder.knot_dt, drawn.centres.dtype, drawn.centres.device)
    return rollout(drawn.centres, drawn.velocities, times, float(times[config.t0_index]))


def decode_moving(positions: torch.Tensor, plans: Plans, config: DynaLfLHConfig) -> DecoderResult:
    """The plans the decoder makes from obstacles at positions (B, N, 34, 2), present at every reference time."""
    presence = torch.ones(positions.shape[:3], dtype=positions.dtype, device=positions.device)
    return solve(plans.reference_pts, positions, config.obstacle_radius, presence, config.decoder.params())


def draw_and_decode(
    model: MotionHallucinator,
    plans: Plans,
    moving: bool,
    config: DynaLfLHConfig,
    generator: torch.Generator | None,
) -> tuple[MotionDraw, torch.Tensor, DecoderResult, MotionLossTerms]:
    """One draw for ``plans``, its rolled-out positions, its decoding and its loss terms."""
    drawn = model(plans.encoder, moving, generator)
    positions = rolled_out(drawn, config)
    decoded = decode_moving(positions, plans, config)
    return drawn, positions, decoded, motion_loss_terms(plans, drawn, positions, decoded, config)


class MotionTrainer(Trainer):
    """Trains one ``MotionHallucinator`` on ``plans`` under a ``DynaLfLHConfig`` (see the module)."""

    def __init__(
        self,
        config: DynaLfLHConfig,
        plans: Plans,
        device: torch.device,
        checkpoint: StorePath | None = None,
    ):
        super().__init__(config, plans, device, None)
        self.motion_config = config
        self.model = MotionHallucinator.from_config(config, config.seed).to(device)  # type: ignore[assignment]
        self.optimizer = torch.optim.AdamW(
            self.model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay, fused=True
        )
        self.checkpoint = checkpoint
        state = load_checkpoint(checkpoint) if checkpoint is not None else None
        if state is not None:
            self._restore(state)

    def step(self, batch: Plans, plan: EpochPlan) -> tuple[dict[str, float], int]:
        """One optimiser step on ``batch`` under ``plan`` (phase 1 static, phase 2 moving)."""
        model = self.model
        assert isinstance(model, MotionHallucinator)
        _, _, decoded, terms = draw_and_decode(
            model, batch, plan.phase == 2, self.motion_config, self.generators["sample"]
        )
        total = terms.total(plan.weights)
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        self.optimizer.step()
        values = (terms.recon, terms.prior, terms.obstacle_overlap, terms.plan_overlap, total)
        return {key: value.item() for key, value in zip(LOSS_COLUMNS, values)}, decoded.fallbacks

    def validate(self, mask: MaskMode) -> float:
        """Mean reconstruction loss of the held-out windows, noise fixed across epochs; ``mask`` tells
        the phase (ones: phase 1, static)."""
        if len(self.val_plans) == 0:
            return float("nan")
        model = self.model
        assert isinstance(model, MotionHallucinator)
        generator = torch.Generator(device=self.device).manual_seed(self.config.seed + 2)
        model.eval()
        with torch.no_grad():
            terms = draw_and_decode(
                model, self.val_plans, mask.kind != "ones", self.motion_config, generator
            )[3]
        model.train()
        return float(terms.recon)

    def _epoch(self, epoch: int) -> dict[str, float | int]:
        row = super()._epoch(epoch)
        return {**row, "tau": float("nan"), "hard": False}
