"""Planner batches: the per-position targets of a loader batch, clipping, and the training augmentation.

A loader item at step t (``lfhcp_data.loader``) is the public window of start s = t - L
(``LfD_2D/dataloader.py:196-216``, autoregressive): scans[s+1 : s+1+L], goal[s+L], and the actions
cmd[s : s+L+N] = cat(past_actions, future_actions). Position i (0 .. L-1) sees the past action
cmd[s+i] and is trained on the next N actions, actions[i+1 : i+1+N] (``LfD_main.py:162-167``).

Augmentation, training only (``dataloader.py:232-273`` via ``LfD_main.py:109``): with probability p
mirror the item (beams reversed, omega negated in every action, the goal's y negated), clip the
ranges to the maximum range, then add Gaussian noise to every beam. Validation and test only clip.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from lfhcp_data.config.planner import PlannerConfig


@dataclass(frozen=True)
class PlannerBatch:
    """B planner items. scans (B, L, 720) float32 m, past_actions (B, L, 2) and future_actions
    (B, N, 2) float32 (v m/s, omega rad/s), goal (B, 2) float32 unit vector, robot frame."""

    scans: torch.Tensor
    past_actions: torch.Tensor
    goal: torch.Tensor
    future_actions: torch.Tensor

    @classmethod
    def from_loader(cls, batch: dict[str, torch.Tensor]) -> PlannerBatch:
        """The four planner tensors of a ``LfHCPDataset`` batch (its other keys are dropped)."""
        return cls(batch["scans"], batch["past_actions"], batch["goal"], batch["future_actions"])

    def __len__(self) -> int:
        return len(self.goal)

    def to(self, device: torch.device | str) -> PlannerBatch:
        """The same batch on ``device``."""
        return PlannerBatch(
            *(
                t.to(device, non_blocking=True)
                for t in (self.scans, self.past_actions, self.goal, self.future_actions)
            )
        )

    def targets(self) -> torch.Tensor:
        """(B, L, N, 2): at position i the N actions after the past action of position i."""
        actions = torch.cat(
            [self.past_actions, self.future_actions], dim=1
        )  # (B, L+N, 2) = cmd[s .. s+L+N-1]
        horizon = self.future_actions.shape[1]
        return actions[:, 1:].unfold(1, horizon, 1).transpose(-1, -2)


def flipped(batch: PlannerBatch, mirror: torch.Tensor) -> PlannerBatch:
    """``batch`` with the items where ``mirror`` (B,) bool is set mirrored left-right: beam order
    reversed, omega of every past and future action negated, the goal's y negated."""
    sign = torch.where(mirror, -1.0, 1.0).to(batch.goal.dtype)  # (B,)
    actions_sign = torch.stack([torch.ones_like(sign), sign], dim=-1)[:, None, :]  # (B, 1, 2)
    scans = torch.where(mirror[:, None, None], batch.scans.flip(-1), batch.scans)
    return PlannerBatch(
        scans,
        batch.past_actions * actions_sign,
        batch.goal * actions_sign[:, 0],
        batch.future_actions * actions_sign,
    )


def clipped(batch: PlannerBatch, max_range: float) -> PlannerBatch:
    """``batch`` with every range above ``max_range`` m set to it (validation and test)."""
    return replace(batch, scans=batch.scans.clamp(max=max_range))


def augmented(batch: PlannerBatch, config: PlannerConfig, generator: torch.Generator) -> PlannerBatch:
    """The training view of ``batch``: mirrored with probability ``flip_probability``, clipped to
    ``max_range``, then N(0, noise_sigma) m noise on every beam. Draws B uniforms, then B x L x 720
    normals, from ``generator`` (on the batch's device)."""
    mirror = torch.rand(len(batch), generator=generator, device=batch.goal.device) < config.flip_probability
    out = clipped(flipped(batch, mirror), config.max_range)
    if config.noise_sigma == 0:
        return out
    noise = torch.randn(out.scans.shape, generator=generator, device=out.scans.device, dtype=out.scans.dtype)
    return replace(out, scans=out.scans + config.noise_sigma * noise)
