"""The ``straight`` baseline: drive at the goal, avoid nothing (the floor of every table)."""

from __future__ import annotations

import numpy as np

from lfhcp_data.evaluate.planners.base import Observation, goal_direction

CRUISE_SPEED = 1.0
"""m/s: about the recorded Jackal's cruise speed (docs/method.md section 1: about 0.8 m/s), so the row
shows what a planner that ignores the obstacles meets at a planner-like pace."""
HEADING_GAIN = 2.0
"""rad/s of turn per rad of heading error."""


class StraightPlanner:
    """Turn towards the goal (in place while it is more than 90 degrees off), else drive at it."""

    def __init__(self, speed: float = CRUISE_SPEED, heading_gain: float = HEADING_GAIN):
        self.speed, self.heading_gain = speed, heading_gain
        self._n = 0

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes (the planner keeps no state)."""
        self._n = n_episodes

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2): v = speed while the goal is ahead, omega proportional to its bearing."""
        direction = goal_direction(observation.pose, observation.goal).astype(np.float64)
        bearing = np.arctan2(direction[:, 1], direction[:, 0])
        v = np.where(np.abs(bearing) < np.pi / 2, self.speed, 0.0)
        return np.column_stack([v, self.heading_gain * bearing])

    def interventions(self) -> np.ndarray:
        """No safety check: zeros (B,)."""
        return np.zeros(self._n, dtype=np.int64)
