"""Approach coverage: where critical obstacles are, and how fast they close in, while they close in.

The four-way DCS counts where an obstacle is and how it moves, not whether it comes at the robot:
many obstacle-steps of a dataset move away from it or pass by. Closed-loop collisions come from
obstacles that close in, from ahead or the side (docs/evaluation.md "Why an episode failed"), so
this grid scores only the steps whose closing speed is in [0, 4] m/s: which distances, bearings and
rates of approach a planner trained on the dataset was shown (docs/method.md section 8).

A module of its own, outside the package's ``__init__``: only the coverage stage reads it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from lfhcp_data.kernels.coverage.bins import PAPER_BINS, BinSpec
from lfhcp_data.kernels.coverage.grid import MinIdGrid

APPROACH_COMPONENTS = ("r", "theta", "closing")
"""Column order of approach points: an obstacle's distance and bearing, then its closing speed."""
#: Closing speeds scored: 0 to 4 m/s (an obstacle at up to 2 m/s meeting a robot at up to 2 m/s), 0.25 m/s bins.
CLOSING_BINS = BinSpec("closing", 0.0, 4.0, 0.25)


def closing_speeds(
    robot_pose: np.ndarray, obstacle_pos: np.ndarray, obstacle_vel: np.ndarray, dt: float
) -> np.ndarray:
    """How fast each obstacle's centre nears the robot's, float64 (..., T) m/s: -d|p_o - p_r|/dt.

    robot_pose (..., T, 3): robot x, y (m) and yaw at T >= 2 steps ``dt`` s apart, window frame (its
    velocity is the central difference of the positions, one-sided at the ends); obstacle_pos and
    obstacle_vel (..., T, 2): centre (m) and velocity (m/s), broadcasting with the poses. Positive
    while the two close in; NaN where the centres coincide or an input is NaN.
    """
    pose = np.asarray(robot_pose, dtype=np.float64)
    pos = np.asarray(obstacle_pos, dtype=np.float64)
    vel = np.asarray(obstacle_vel, dtype=np.float64)
    if pose.ndim < 2 or pose.shape[-1] != 3 or pose.shape[-2] < 2:
        raise ValueError(f"robot_pose must have shape (..., T >= 2, 3), got {pose.shape}")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    robot_vel = np.gradient(pose[..., :2], dt, axis=-2)
    rel, rel_vel = pos - pose[..., :2], vel - robot_vel
    distance = np.sqrt((rel * rel).sum(-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(distance > 0, -(rel * rel_vel).sum(-1) / distance, np.nan)


def approach_bins(r: BinSpec = PAPER_BINS[0], theta: BinSpec = PAPER_BINS[1]) -> tuple[BinSpec, ...]:
    """The approach grid (r, theta, closing): one r and one theta `BinSpec`, then `CLOSING_BINS`."""
    return (r, theta, CLOSING_BINS)


class ApproachCoverageAccumulator(MinIdGrid):
    """Coverage of (r, theta, closing speed) of obstacle-steps, over every joint bin (19 x 72 x 16 =
    21,888 on the paper's r and theta bins). Points moving apart (closing < 0) are out of bounds.

    bins: three `BinSpec`s named r, theta, closing (default `approach_bins()`).
    """

    def __init__(self, bins: Sequence[BinSpec] | None = None):
        super().__init__(approach_bins() if bins is None else bins)
        if self.names != APPROACH_COMPONENTS:
            raise ValueError(
                f"ApproachCoverageAccumulator bins must be named {APPROACH_COMPONENTS}, got {self.names}"
            )

    def dcs(self, below: int | None = None) -> float:
        """Approach coverage (percent of the joint bins hit, by ids < below only)."""
        return self._percent(int(self.occupied(None, below).sum()), None)

    def curve(self, sample_counts: Iterable[int]) -> list[tuple[int, float]]:
        """(S, approach coverage percent using only sample ids below S) per S."""
        return self._curve(sample_counts, None)
