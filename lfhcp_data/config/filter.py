"""Parameters of the ``filter`` stage: sample critical points from h_psi, select and keep them.

Defaults are the paper's (METHOD.md section 5); the public code's ``LfH/eval.py`` adds two rules
that are options here, off by default: a retry of rejected windows (``max_tries``, public 10) and
an absolute-loss rule (``absolute_loss_keep``, public 5.0).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import StrictModel


class FilterConfig(StrictModel):
    """Critical-point sampling, greedy forward selection and the acceptance rules."""

    samples_per_window: int = Field(1, ge=1, le=1000, description="S1: independent draws of the N obstacles per window, each selected and judged on its own (draws; paper 1).")
    time_from: Literal["sample", "argmax"] = Field("sample", description="t_crit: argmax of a hard Gumbel-softmax sample of the time logits (public code), or of the logits themselves.")
    max_obstacles: int = Field(7, ge=1, le=64, description="Nmax: most obstacles kept per window (obstacles).")
    min_improvement: float = Field(0.01, ge=0, lt=1, description="A selection round must lower the loss by at least this share of the previous loss, else selection stops (fraction).")
    max_loss_ratio: float = Field(0.10, gt=0, le=10, description="Keep a window only if its final loss is at most this share of the obstacle-free baseline (fraction).")
    t_crit_clearance: float = Field(0.2, ge=0, le=10, description="Reject a window whose kept obstacle's centre lies within radius + this of the reference point at its own t_crit (m; public 0.5 x 0.4 m).")
    absolute_loss_keep: float | None = Field(None, gt=0, description="Public-code rule: also keep a window failing max_loss_ratio when its final loss is at most this (loss units of the training log; public 5.0). None: off.")
    max_tries: int = Field(1, ge=1, le=1000, description="Draws per window slot until one is accepted (tries; public code 10).")
    batch_windows: int = Field(256, ge=1, le=1_000_000, description="Windows decoded together, times their candidate obstacles, in each selection round (windows).")
    seed: int = Field(0, ge=0, description="Seed of the location and time sampling.")
