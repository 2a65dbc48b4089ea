"""The deployment's optional safety check around a planner: stop, and back up when stopping fails.

``LfD_2D/run_policy.py`` lines 364-381: while the command fails the rollout check against the
current scan (:func:`lfhcp_data.kernels.sim.safety.command_unsafe`), the first time it becomes
a stop (0, 0); if the stop fails the check too (something already inside the box), the robot backs
up at -0.2 m/s with no turn. The planner behind the guard keeps its own outputs (the learned
planner's past-action buffer holds the policy's command, not the executed one, as there).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from lfhcp_data.evaluate.planners.base import Observation, Planner
from lfhcp_data.kernels.sim.safety import command_unsafe


class SafetyGuard:
    """A planner whose commands pass the public code's safety check first (see the module notes)."""

    def __init__(
        self, inner: Planner, *, metric: Literal["euclidean", "l1"] = "euclidean", backup_speed: float = -0.2
    ):
        self.inner, self.metric, self.backup_speed = inner, metric, backup_speed
        self._replaced = np.zeros(0, dtype=np.int64)

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes of the inner planner and clear the counts."""
        self.inner.reset(n_episodes)
        self._replaced = np.zeros(n_episodes, dtype=np.int64)

    def act(self, observation: Observation) -> np.ndarray:
        """The inner planner's commands (B, 2), with failing ones replaced by a stop or a back-up."""
        command = np.array(self.inner.act(observation), dtype=np.float64)
        unsafe = command_unsafe(observation.scan, command, metric=self.metric) & observation.active
        if unsafe.any():
            stop_fails = command_unsafe(
                observation.scan[unsafe], np.zeros((int(unsafe.sum()), 2)), metric=self.metric
            )
            command[unsafe] = np.where(stop_fails[:, None], [self.backup_speed, 0.0], [0.0, 0.0])
            self._replaced += unsafe
        return command

    def interventions(self) -> np.ndarray:
        """Commands (B,) replaced by a stop or a back-up in each episode so far."""
        return self._replaced.copy()
