"""The uniform cubic B-spline of the plan (docs/method.md section 2).

Knots ``k * dt`` for k = -3 ... 34 (38 knots) give C = 34 control points. The plan is sampled at
233 times ``linspace(knot[3], knot[-4], 233)`` = 0 ... 4.65 s, and the 34 reference times
``k * dt`` for k = -1 ... 32 map to odometry offsets ``round(t * 50)`` (half to even).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline

DEGREE = 3
N_CONTROL = 34
KNOT_DT = 0.15
ODOM_HZ = 50
PLAN_STEPS = 233


def knot_vector(knot_dt: float = KNOT_DT, n_control: int = N_CONTROL) -> np.ndarray:
    """The clamped-free uniform knots ``k * dt`` for k = -3 ... n_control: shape (n_control + 4,)."""
    return np.arange(-DEGREE, n_control + 1, dtype=np.float64) * knot_dt


def reference_times(knot_dt: float = KNOT_DT, n_control: int = N_CONTROL) -> np.ndarray:
    """Times of the reference points, ``k * dt`` for k = -1 ... n_control - 2: shape (n_control,)."""
    return np.arange(-1, n_control - 1, dtype=np.float64) * knot_dt


def reference_offsets(
    knot_dt: float = KNOT_DT, n_control: int = N_CONTROL, odom_hz: int = ODOM_HZ
) -> np.ndarray:
    """Odometry step offsets of the reference points: -8, 0, 8, 15, 22, 30, ... , 240 (int64, (34,)).

    ``np.round`` rounds half to even, as the public code does; 7.5 * k is exact in float64.
    """
    return np.round(np.arange(-1, n_control - 1) * knot_dt * odom_hz).astype(np.int64)


@dataclass(frozen=True)
class BasisMatrices:
    """Maps control points (34, 2) to plan positions and velocities (233, 2): ``pos = position @ Q``."""

    position: np.ndarray  # (233, 34) float64
    velocity: np.ndarray  # (233, 34) float64, d/dt of position, 1/s
    times: np.ndarray  # (233,) float64, s


@lru_cache(maxsize=8)
def basis_matrices(
    knot_dt: float = KNOT_DT, n_control: int = N_CONTROL, plan_steps: int = PLAN_STEPS
) -> BasisMatrices:
    """Evaluate the B-spline basis and its first derivative at the plan's sample times."""
    knots = knot_vector(knot_dt, n_control)
    times = np.linspace(knots[DEGREE], knots[-DEGREE - 1], plan_steps)
    spline = BSpline(knots, np.eye(n_control), DEGREE, extrapolate=False)
    position = spline(times)
    velocity = spline.derivative(1)(times)
    for m in (position, velocity):
        m.setflags(write=False)
    times.setflags(write=False)
    return BasisMatrices(position=position, velocity=velocity, times=times)
