"""Parameters of the Dyna-LfLH baseline (docs/method.md section 12): h_psi with a velocity head.

``[hallucinate] method = "dyna-lflh"`` selects it. Every key of the LfH-CP ``[hallucinate]`` table
keeps its meaning, except the two phases: phase 1 is the public code's training stage 1 (static
obstacles, velocity 0, masks of ones: ``LfH/model.py:180-183, 296-298`` of ``Saadmaghani/LfH-CP``
at ``cbe19ed``) and phase 2 its stage 3 (moving obstacles decoded with masks of ones,
``LfH/model.py:389-392``); the Gumbel keys (``tau_*``) are unused, for no mask is learned. The
public code leaves these choices open, each a key here: which epochs (``phase1_epochs``,
``phase2_epochs``), the velocity prior (``velocity_prior_weight``, ``velocity_prior_std``), when
the learned position holds (``t0_index``) and at which times the regularisers see an obstacle
(``regularise_at``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from lfhcp_data.config.hallucinate import HallucinateConfig

LFH_CP = "lfh-cp"
"""The method of a ``[hallucinate]`` table without a ``method`` key (``HallucinateConfig``)."""
DYNA_LFLH = "dyna-lflh"
METHODS = (LFH_CP, DYNA_LFLH)
"""The hallucination methods a ``[hallucinate]`` table may name."""


class DynaLfLHConfig(HallucinateConfig):
    """h_psi with a position and a constant velocity per obstacle, present for the whole window."""

    method: Literal["dyna-lflh"] = Field(
        description="The hallucination method: dyna-lflh, the paper's baseline (absent: lfh-cp)."
    )
    t0_index: int = Field(
        1,
        ge=0,
        le=33,
        description=(
            "Reference time t0 = (t0_index - 1) x knot_dt at which an obstacle is at its learned position: its centre at "
            "reference time t is loc + vel (t - t0). 1: t0 = 0 s, the plan's start, as the tracks obs_loc + obs_vel * t "
            "of the paper's column (visualization/coverage_metric.ipynb, cell 2). The public rollout takes t0 from a "
            "hard Gumbel sample of the time head instead (LfH/model.py:562-575), which is not ported (no mask is learned)."
        ),
    )
    regularise_at: Literal["t0", "every_time"] = Field(
        "t0",
        description=(
            "Where the prior (critical_distance), plan_overlap and obstacle_overlap see an obstacle: t0, its learned position at "
            "reference time t0 only (the public stage-3 loss takes the un-rolled loc with the one-hot time index, LfH/LfH_main.py:231-233, "
            "LfH/model.py:445, 492, 520), or every_time, its rolled-out centre at all 34 reference times. The gaussian prior is on loc either way."
        ),
    )
    velocity_prior_weight: float = Field(
        0.0,
        ge=0,
        le=1e6,
        description="Weight of -log N(vel; 0, velocity_prior_std^2) summed over obstacles, in phase 2 (public code 0: its loss has no velocity term, LfH/model.py:428-560).",
    )
    velocity_prior_std: float = Field(
        1.0,
        gt=0,
        le=100,
        description="Standard deviation of the velocity prior per axis (m/s); used only when velocity_prior_weight > 0.",
    )
