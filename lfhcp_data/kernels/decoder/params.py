"""The decoder's parameters as plain numbers: the Ego-Planner objective's weights and limits, and the
solver's caps (docs/method.md section 3).

Defaults are the public code's ``optimization_params`` (``LfH/params.json``) and its knot spacing.
The configuration layer (:class:`lfhcp_data.config.decoder.DecoderConfig`) checks every range and
builds these with :meth:`~lfhcp_data.config.decoder.DecoderConfig.params`; the kernels take them
as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

from lfhcp_data.kernels.bspline import KNOT_DT


@dataclass(frozen=True)
class DecoderParams:
    """Weights (ls, lc, lf), limits (vmax m/s, amax m/s^2), clearance (m), knot spacing (s) and the
    Newton caps (steps; the step tolerance in m)."""

    smoothness_weight: float = 1.0
    collision_weight: float = 0.1
    feasibility_weight: float = 1.0
    max_velocity: float = 2.0
    max_acceleration: float = 10.0
    clearance: float = 0.4
    knot_dt: float = KNOT_DT
    max_iterations: int = 50
    undamped_steps: int = 8
    step_tolerance: float = 1e-10
