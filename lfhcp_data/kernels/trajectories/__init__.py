"""Obstacle trajectory kernels of the ``sample`` stage: g(K) and the two augmentations.

- ``critical``: trajectories through the critical points (first, second or third order).
- ``random_obstacles``: non-critical dynamic obstacles around the plan.
- ``open_space``: the rule that picks obstacle-free, fast, goal-aligned windows.
- ``motion``: the plan's time axes, the motion law and the clearance / field-of-view tests.
- ``params``: ``TrajectoryParams``, ``sample_rng`` (the per-(window, sample) generator) and
  ``window_rng`` (the per-window one of the public batch rule).

Pure numpy, no I/O. Every array is in the window frame (robot frame of the base pose).
"""

from __future__ import annotations

from lfhcp_data.kernels.trajectories.critical import (
    CRITICAL_NO_VALID_TRAJECTORY,
    CRITICAL_TOO_FEW_IN_BATCH,
    CriticalFailure,
    CriticalSample,
    sample_critical_batches,
    sample_critical_obstacles,
)
from lfhcp_data.kernels.trajectories.motion import (
    check_indices,
    evaluate_motion,
    motion_positions,
    odometry_times,
    reference_clock_times,
)
from lfhcp_data.kernels.trajectories.open_space import (
    aligned_fraction,
    command_directions,
    goal_directions,
    is_open_space,
)
from lfhcp_data.kernels.trajectories.params import TrajectoryParams, sample_rng, window_rng
from lfhcp_data.kernels.trajectories.random_obstacles import RandomSample, sample_random_obstacles

__all__ = [
    "CRITICAL_NO_VALID_TRAJECTORY",
    "CRITICAL_TOO_FEW_IN_BATCH",
    "CriticalFailure",
    "CriticalSample",
    "RandomSample",
    "TrajectoryParams",
    "aligned_fraction",
    "check_indices",
    "command_directions",
    "evaluate_motion",
    "goal_directions",
    "is_open_space",
    "motion_positions",
    "odometry_times",
    "reference_clock_times",
    "sample_critical_batches",
    "sample_critical_obstacles",
    "sample_random_obstacles",
    "sample_rng",
    "window_rng",
]
