"""Parameters of the ``filter`` stage: sample critical points from h_psi, select and keep them.

Defaults are the paper's (docs/method.md section 5). The public code's ``LfH/eval.py`` (at commit
``cbe19ed`` of ``Saadmaghani/LfH-CP``) applies rules the paper does not state; each is an option
here, off by default and set by ``pipelines/public.toml``: redraws (``max_tries``), the low-loss
keep (``absolute_loss_keep``), its ratio (``loss_ratio``), keeping the first obstacle
(``keep_first_obstacle``) and evaluating every 4th window of stride-1 training windows
(``window_stride``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from lfhcp_data.config.base import MAX_SEED, StrictModel
from lfhcp_data.kernels.selection_rules import SelectionRules


class FilterConfig(StrictModel):
    """Critical-point sampling, greedy forward selection and the acceptance rules."""

    draws_per_window: int = Field(
        1,
        ge=1,
        le=1000,
        description="S1: independent draws of the N obstacles per window, each selected and judged on its own (draws; paper 1; public LfH/eval.py:333 sample_per_traj = 1).",
    )
    time_from: Literal["sample", "argmax"] = Field(
        "sample",
        description="t_crit: argmax of a hard Gumbel-softmax sample of the time logits (public LfH/eval.py:158, the starting tau set to the final one), or of the logits themselves.",
    )
    max_obstacles: int = Field(
        7,
        ge=1,
        le=64,
        description="Nmax: most obstacles kept per window (obstacles; paper; public LfH/eval.py:341).",
    )
    min_improvement: float = Field(
        0.01,
        ge=0,
        lt=1,
        description="A selection round must lower the loss by at least this share of the previous loss, else selection stops (fraction; paper 1 %; public LfH/eval.py:76-79, 343).",
    )
    max_loss_ratio: float = Field(
        0.10,
        gt=0,
        le=10,
        description="Keep a window only if its loss_ratio is at most this (fraction; paper: a 90 % reduction; public LfH/eval.py:130, 345).",
    )
    loss_ratio: Literal["paper", "public"] = Field(
        "paper",
        description=(
            "The ratio max_loss_ratio bounds. paper: the final training loss (positions and velocities) over the loss of the decoder's "
            "obstacle-free plan. public: the positions-only loss (summed over steps, mean over x and y; LfH/eval.py:74) over the plan's "
            "squared distance to the chord from its first to its last position, summed over steps and over x and y (LfH/eval.py:122-127)."
        ),
    )
    keep_first_obstacle: bool = Field(
        False,
        description="Public-code rule: round 0 always keeps its best obstacle and the min_improvement test starts at round 1 (LfH/eval.py:76-84, `if round > 0`). Off (paper): round 0 must beat the obstacle-free baseline too.",
    )
    t_crit_clearance: float = Field(
        0.2,
        ge=0,
        le=10,
        description="Reject a window whose kept obstacle's centre lies within radius + this of the reference point at its own t_crit (m; paper; public LfH/eval.py:96, 337: 0.5 x the 0.4 m clearance).",
    )
    absolute_loss_keep: float | None = Field(
        None,
        gt=0,
        description="Public-code rule: also keep a window failing max_loss_ratio when its final training loss is at most this (loss units of the training log; public 5.0, LfH/eval.py:133, 141, 344). None: off (paper).",
    )
    max_tries: int = Field(
        1,
        ge=1,
        le=1000,
        description="Draws per window slot until one is accepted (tries; paper 1; public 10, LfH/eval.py:218-232, 338).",
    )
    window_stride: int = Field(
        1,
        ge=1,
        le=1000,
        description="Evaluate only the windows whose window_id is a multiple of this; the others are neither judged nor sampled (windows; paper 1: every window of the window stage; public 4 on stride-1 windows, LfH/eval.py:194, 334, while h_psi trains on all of them).",
    )
    batch_windows: int = Field(
        256,
        ge=1,
        le=1_000_000,
        description="Windows decoded together, times their candidate obstacles, in each selection round (windows); never changes the result.",
    )
    seed: int = Field(0, ge=0, le=MAX_SEED, description="Seed of the location and time sampling.")

    def rules(self) -> SelectionRules:
        """The selection kernel's thresholds of this configuration."""
        return SelectionRules(
            max_obstacles=self.max_obstacles,
            min_improvement=self.min_improvement,
            max_loss_ratio=self.max_loss_ratio,
            t_crit_clearance=self.t_crit_clearance,
            absolute_loss_keep=self.absolute_loss_keep,
            loss_ratio=self.loss_ratio,
            keep_first_obstacle=self.keep_first_obstacle,
        )
