"""Parameters of the differentiable decoder d, the Ego-Planner problem of docs/method.md section 3.

The defaults are the kernel's (:class:`lfhcp_data.kernels.decoder.params.DecoderParams`: the public
code's ``optimization_params`` of ``LfH/params.json`` and its knot spacing); the solver fields bound
the batched semi-smooth Newton iteration. This model checks every range once; :meth:`DecoderConfig.params`
hands the kernel plain numbers.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator

from lfhcp_data.config.base import StrictModel
from lfhcp_data.kernels.bspline import KNOT_DT as KNOT_DT_S
from lfhcp_data.kernels.decoder.params import DecoderParams

DEFAULT = DecoderParams()


class DecoderConfig(StrictModel):
    """Weights, limits, clearance and knot spacing of the decoder's objective, plus solver caps."""

    smoothness_weight: float = Field(
        DEFAULT.smoothness_weight,
        gt=0.0,
        description="ls: weight of sum(acc^2 + jerk^2), the raw 2nd and 3rd differences of the control points (1/m^2).",
    )
    collision_weight: float = Field(
        DEFAULT.collision_weight,
        ge=0.0,
        description="lc: weight of the squared collision hinges, in m (1/m^2).",
    )
    feasibility_weight: float = Field(
        DEFAULT.feasibility_weight,
        ge=0.0,
        description=(
            "lf: weight of the squared velocity (m/s, divided by dt^2) and acceleration (m/s^2) limit hinges "
            "(a dimensionless multiplier, the public code's lambda_feasibility)."
        ),
    )
    max_velocity: float = Field(
        DEFAULT.max_velocity, ge=0.0, description="vmax: per-axis velocity limit (m/s)."
    )
    max_acceleration: float = Field(
        DEFAULT.max_acceleration, ge=0.0, description="amax: per-axis acceleration limit (m/s^2)."
    )
    clearance: float = Field(
        DEFAULT.clearance,
        ge=0.0,
        description="Distance kept from an obstacle's surface, also widening the activation test (m).",
    )
    knot_dt: float = Field(
        KNOT_DT_S,
        ge=KNOT_DT_S,
        le=KNOT_DT_S,
        description=(
            "Knot spacing of the cubic B-spline (s). Fixed at 0.15: the window stage fits every plan "
            "on 0.15 s knots (the reference offsets on the 50 Hz clock, docs/method.md section 2), so the "
            "decoder must use the same spacing."
        ),
    )
    max_iterations: int = Field(
        DEFAULT.max_iterations,
        ge=1,
        le=10_000,
        description="Newton steps before a sample falls back to the obstacle-free plan (steps).",
    )
    undamped_steps: int = Field(
        DEFAULT.undamped_steps,
        ge=0,
        le=10_000,
        description=(
            "Full Newton steps a sample takes before the exact line search takes over (steps): "
            "full steps find chains of active limits fastest, the line search guarantees convergence."
        ),
    )
    step_tolerance: float = Field(
        DEFAULT.step_tolerance,
        gt=0.0,
        description="A sample has converged once its Newton step is at most this long in every coordinate (m).",
    )

    def params(self) -> DecoderParams:
        """The kernel's parameters of this configuration."""
        return DecoderParams(
            smoothness_weight=self.smoothness_weight,
            collision_weight=self.collision_weight,
            feasibility_weight=self.feasibility_weight,
            max_velocity=self.max_velocity,
            max_acceleration=self.max_acceleration,
            clearance=self.clearance,
            knot_dt=self.knot_dt,
            max_iterations=self.max_iterations,
            undamped_steps=self.undamped_steps,
            step_tolerance=self.step_tolerance,
        )

    @field_validator("knot_dt", mode="before")
    @classmethod
    def _knot_dt_is_fixed(cls, value: Any) -> Any:
        """Refuse any other spacing with the reason, before the bounds' generic message."""
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value != KNOT_DT_S:
            raise ValueError(
                f"knot_dt is fixed at {KNOT_DT_S} s, got {value}: the window stage fits plans on "
                f"{KNOT_DT_S} s knots (kernels.bspline.KNOT_DT, the reference offsets on the 50 Hz "
                "odometry clock), and a decoder with another spacing would decode different plans"
            )
        return value
