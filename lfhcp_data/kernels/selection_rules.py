"""The rules of critical-point selection and acceptance, and the names of a window's outcomes.

Plain numbers and names, no torch: the configuration builds :class:`SelectionRules`
(``FilterConfig.rules()``), the report reads :data:`REASONS`, and neither loads the selection
kernel (:mod:`lfhcp_data.kernels.selection`) that applies them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

LossRatio = Literal["paper", "public"]

REASONS = ("accepted", "no_useful_obstacle", "too_close_at_t_crit", "loss_ratio")
"""Stable names of a window's outcome; ``Selection.reason`` indexes this tuple."""
ACCEPTED, NO_USEFUL_OBSTACLE, TOO_CLOSE, LOSS_RATIO = range(len(REASONS))


@dataclass(frozen=True)
class SelectionRules:
    """The thresholds of selection and acceptance (FilterConfig's, as plain numbers)."""

    max_obstacles: int = 7
    min_improvement: float = 0.01
    max_loss_ratio: float = 0.10
    t_crit_clearance: float = 0.2
    absolute_loss_keep: float | None = None
    loss_ratio: LossRatio = "paper"
    keep_first_obstacle: bool = False

    def __post_init__(self) -> None:
        if self.max_obstacles < 1:
            raise ValueError(f"max_obstacles must be at least 1, got {self.max_obstacles}")
        if not 0 <= self.min_improvement < 1:
            raise ValueError(f"min_improvement must be in [0, 1), got {self.min_improvement}")
        if not self.max_loss_ratio > 0:
            raise ValueError(f"max_loss_ratio must be positive, got {self.max_loss_ratio}")
        if self.t_crit_clearance < 0:
            raise ValueError(f"t_crit_clearance must be non-negative, got {self.t_crit_clearance}")
        if self.absolute_loss_keep is not None and not self.absolute_loss_keep > 0:
            raise ValueError(f"absolute_loss_keep must be positive or None, got {self.absolute_loss_keep}")
        if self.loss_ratio not in ("paper", "public"):
            raise ValueError(f"loss_ratio must be 'paper' or 'public', got {self.loss_ratio!r}")
