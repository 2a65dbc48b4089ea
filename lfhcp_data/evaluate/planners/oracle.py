"""Two ceilings for what a scan-based planner can reach in a world set: references, not planners to deploy.

``oracle`` is privileged: it reads the worlds (every obstacle's track, the future included, and
every wall). ``oracle-sensed`` knows only what a scan could tell: the walls and the obstacles whose
disc lies within the sensor's range and field of view now, with their present position and
velocity (measured over one scan period, as two scans would show it), predicted at constant
velocity. The distance from a learned planner's success to ``oracle-sensed``'s is the headroom its
data could close; to ``oracle``'s, what no planner without foresight can.

Both are the same sampling MPC. At every control step, for each episode, every constant command
(v, omega) of a grid within the drive limits is rolled out over ``horizon_s`` at ``step_s`` with
the acceleration limits, and a rollout whose footprint (enlarged by ``margin_m``) touches a wall or
a predicted obstacle disc at any of its steps is rejected. Of the clear rollouts the one ending
nearest the goal wins (ties: the faster); when none is clear, the one whose first contact comes
latest. Everything is vectorised over episodes x commands x steps; deterministic. It is greedy over
one horizon: a wall across the line to the goal is a local minimum it does not leave (DynaBARN's
walls are the arena's sides, beside and behind the robot's path, never across it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfhcp_data.evaluate.planners.base import Observation, WorldView
from lfhcp_data.kernels.sensor import FOV_DEG, MAX_RANGE
from lfhcp_data.kernels.sim.footprint import JACKAL_LENGTH, JACKAL_WIDTH, box_circle_gaps, box_wall_gaps
from lfhcp_data.kernels.sim.kinematics import JACKAL, advance_pose, ramp_velocity, wrap_angle

SCAN_PERIOD_S = 0.1
"""Seconds between two scans (10 Hz): what oracle-sensed's velocities are measured over."""


@dataclass(frozen=True)
class OracleParameters:
    """The MPC's numbers (units m, s, rad); every one is a ``--planner-option oracle:KEY=VALUE``."""

    horizon_s: float = 3.0
    step_s: float = 0.1
    speeds: tuple[float, ...] = (-0.5, 0.0, 0.5, 1.0, 1.5, 2.0)
    yaw_rates: tuple[float, ...] = (-3.0, -2.0, -1.2, -0.6, -0.25, 0.0, 0.25, 0.6, 1.2, 2.0, 3.0)
    margin_m: float = 0.05
    sensor_range_m: float = MAX_RANGE
    fov_deg: float = FOV_DEG
    commands: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.horizon_s > 0 and self.step_s > 0 and self.step_s <= self.horizon_s):
            raise ValueError(
                f"need 0 < step_s <= horizon_s, got step_s {self.step_s}, horizon_s {self.horizon_s}"
            )
        if self.margin_m < 0:
            raise ValueError(f"margin_m must be non-negative, got {self.margin_m}")
        v, w = np.meshgrid(np.asarray(self.speeds, float), np.asarray(self.yaw_rates, float), indexing="ij")
        grid = np.clip(
            np.stack([v.ravel(), w.ravel()], axis=-1),
            [-JACKAL.max_speed, -JACKAL.max_yaw_rate],
            [JACKAL.max_speed, JACKAL.max_yaw_rate],
        )
        object.__setattr__(self, "commands", np.unique(grid, axis=0))  # (C, 2)


class OraclePlanner:
    """The sampling MPC over what it is given of the obstacles (see the module notes)."""

    privileged = True

    def __init__(self, parameters: OracleParameters, sensed: bool):
        self.p, self.sensed = parameters, sensed
        self.steps = max(1, round(parameters.horizon_s / parameters.step_s))
        self._n = 0

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes (the planner keeps no state between steps)."""
        self._n = n_episodes

    def interventions(self) -> np.ndarray:
        """No safety check: zeros (B,)."""
        return np.zeros(self._n, dtype=np.int64)

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2); inactive episodes get (0, 0)."""
        if observation.world is None:
            raise ValueError(
                "the oracle planners read the worlds: run them through run_episodes, which gives them"
            )
        out = np.zeros((len(observation.pose), 2))
        rows = np.flatnonzero(observation.active)
        if len(rows):
            out[rows] = self._choose(observation, observation.world, rows)
        return out

    def _choose(self, observation: Observation, world: WorldView, rows: np.ndarray) -> np.ndarray:
        """The chosen command (A, 2) of each active episode ``rows`` (A,)."""
        p, commands = self.p, self.p.commands
        a, c, h = len(rows), len(commands), self.steps
        times = observation.t + p.step_s * np.arange(1, h + 1)  # (H,)
        centres = self._obstacles(observation, world, rows, times)  # (H, A, K, 2)
        radii, walls = world.radii[rows], world.walls[rows]  # (A, K), (A, W, 4)

        pose = np.repeat(observation.pose[rows], c, axis=0)  # (A*C, 3), episode-major
        velocity = np.repeat(observation.velocity[rows], c, axis=0)
        command = np.tile(commands, (a, 1))
        first_hit = np.full(a * c, np.inf)  # s into the horizon of each rollout's first contact
        half = (JACKAL_LENGTH / 2 + p.margin_m, JACKAL_WIDTH / 2 + p.margin_m)
        for k in range(h):
            velocity = ramp_velocity(velocity, command, p.step_s, JACKAL)
            pose = advance_pose(pose, velocity, p.step_s)
            gaps = box_circle_gaps(pose, *half, np.repeat(centres[k], c, axis=0), np.repeat(radii, c, axis=0))
            touching = (gaps <= 0).any(axis=1)
            if walls.shape[1]:
                wall_gaps = box_wall_gaps(pose, *half, np.repeat(walls, c, axis=0))
                touching |= (np.nan_to_num(wall_gaps, nan=np.inf) <= 0).any(axis=1)
            first_hit = np.where(touching & np.isinf(first_hit), (k + 1) * p.step_s, first_hit)

        goal = np.repeat(observation.goal[rows], c, axis=0)
        distance = np.hypot(goal[:, 0] - pose[:, 0], goal[:, 1] - pose[:, 1]).reshape(a, c)
        clear = np.isinf(first_hit).reshape(a, c)
        speed = np.broadcast_to(commands[:, 0], (a, c))
        # Clear rollouts first (nearest the goal, then the fastest); else the latest first contact.
        key = np.where(clear, distance - 1e-6 * speed, 1e6 - first_hit.reshape(a, c))
        return commands[key.argmin(axis=1)]

    def _obstacles(
        self, observation: Observation, world: WorldView, rows: np.ndarray, times: np.ndarray
    ) -> np.ndarray:
        """Obstacle centres (H, A, K, 2) the MPC plans against at ``times`` (H,): the true future
        (oracle), or the sensed obstacles moved at their measured velocity, the rest NaN (oracle-sensed)."""
        if not self.sensed:
            return np.stack([world.centres(t)[rows] for t in times])
        now, before = world.centres(observation.t)[rows], world.centres(observation.t - SCAN_PERIOD_S)[rows]
        pose = observation.pose[rows]
        offset = now - pose[:, None, :2]
        bearing = wrap_angle(np.arctan2(offset[..., 1], offset[..., 0]) - pose[:, None, 2])
        surface = np.hypot(offset[..., 0], offset[..., 1]) - world.radii[rows]
        seen = (surface <= self.p.sensor_range_m) & (np.abs(np.degrees(bearing)) <= self.p.fov_deg / 2)
        velocity = (now - before) / SCAN_PERIOD_S
        ahead = times - observation.t  # (H,)
        predicted = now[None] + ahead[:, None, None, None] * velocity[None]
        return np.where(seen[None, ..., None], predicted, np.nan)


def oracle(**parameters: Any) -> OraclePlanner:
    """The ``oracle`` planner: the MPC on every obstacle's true future (privileged)."""
    return OraclePlanner(OracleParameters(**parameters), sensed=False)


def oracle_sensed(**parameters: Any) -> OraclePlanner:
    """The ``oracle-sensed`` planner: the MPC on what a scan could tell (present positions and
    velocities within range and field of view, predicted at constant velocity)."""
    return OraclePlanner(OracleParameters(**parameters), sensed=True)
