"""What a planner sees and what it must do: the only channel between a planner and the simulator.

A planner drives B episodes in lockstep. At every control step it gets an :class:`Observation`
(the latest LiDAR scans, the robots' own odometry and velocities, their goals) and returns one
command per episode. The observation carries no obstacle state, so a planner cannot see the
obstacle tracks: what it knows of them is what the scans show.

The one exception is a *privileged* planner, a reference rather than a deployable planner (the
``oracle`` ceilings): one whose ``privileged`` attribute is true is also given the worlds
themselves (:class:`WorldView`: every obstacle's track and every wall), and the results mark its
rows so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lfhcp_data.kernels.frames import to_robot_frame


@dataclass(frozen=True)
class WorldView:
    """What only a privileged planner is given of B lockstep episodes' worlds.

    centres(t): the obstacle centres (B, K, 2) m at episode time ``t`` s (NaN in empty slots), at
    any time, future ones included; radii (B, K) m (NaN in empty slots); walls (B, W, 4) m:
    x_min, y_min, x_max, y_max (NaN rows where a world has fewer walls).
    """

    centres: Callable[[float], np.ndarray]
    radii: np.ndarray
    walls: np.ndarray


@dataclass(frozen=True)
class Observation:
    """What the robots know at one control step of B lockstep episodes.

    t: seconds since the episodes started. scan (B, 720) float32 m: the latest scan of each robot
    (the loader's units and values). scan_is_new: whether that scan was taken at this step. pose
    (B, 3) m, m, rad: odometry x, y, yaw in the world frame. velocity (B, 2): the robot's measured
    v (m/s) and omega (rad/s). goal (B, 2) m: each goal in the world frame. active (B,) bool:
    episodes still running (a planner may skip the others; their commands are ignored). world:
    the worlds themselves, for a privileged planner only (None for every other).
    """

    t: float
    scan: np.ndarray
    scan_is_new: bool
    pose: np.ndarray
    velocity: np.ndarray
    goal: np.ndarray
    active: np.ndarray
    world: WorldView | None = None


class Planner(Protocol):
    """A planner of B lockstep episodes (see the module notes)."""

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` fresh episodes (clear every buffer)."""
        ...

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2) v (m/s), omega (rad/s) for this control step."""
        ...

    def interventions(self) -> np.ndarray:
        """Commands (B,) int replaced by a safety check so far in each episode (zeros without one)."""
        ...


def goal_direction(pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Unit vectors (B, 2) float32 from robots at poses (B, 3) to goals (B, 2), robot frame; (1, 0) at the goal.

    The public deployment's local goal (``run_policy.py`` ``get_local_goal``, lines 158-172) is
    the unit vector to the first global-path point farther than 2.25 m, or to the path's end. For
    the straight global path from the robot to the goal every such point lies on the ray to the
    goal, so the local goal is this unit vector for any look-ahead distance.
    """
    dx, dy = goal[:, 0] - pose[:, 0], goal[:, 1] - pose[:, 1]
    ahead, left = to_robot_frame(dx, dy, pose[:, 2])
    norm = np.hypot(ahead, left)
    safe = np.where(norm > 0, norm, 1.0)
    return np.where(norm[:, None] > 0, np.stack([ahead / safe, left / safe], axis=-1), [1.0, 0.0]).astype(
        np.float32
    )
