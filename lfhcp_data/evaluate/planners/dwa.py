"""The ``dwa`` baseline: a dynamic-window approach on the LiDAR scan, tuned as BARN's DWA.

The numbers are the BARN Challenge's move_base DWA baseline (``Daffan/the-barn-challenge``,
``jackal_helper/configs/params/base_local_planner_params.yaml``: TrajectoryPlannerROS with
``dwa: true``, 0.1-0.5 m/s, |omega| <= 1.57 rad/s, in-place turns from 0.314 rad/s, accelerations
10 m/s^2 and 20 rad/s^2 over the 0.05 s control period, 6 x 20 samples, 2.0 s of forward
simulation, scales path 0.75, goal 1.0, obstacle 0.1, escape -0.5 m/s; ``costmap_common_params.yaml``:
footprint 0.42 x 0.33 m padded by 0.1 m, obstacles within 2.5 m, inflation radius 0.30 m; the
local costmap is a 10 m window, so the local goal lies 5 m along the path). What differs from
move_base: the obstacles are the scan's points themselves, not costmap cells (no memory, no
raytrace clearing); the inflation cost of a trajectory is costmap_2d's 252 exp(-10 c) at the
padded footprint's smallest clearance c (scaling factor 10 is costmap_2d's default); distances
are exact in metres; every fourth beam is used. A trajectory whose padded footprint touches a
point is rejected; when no forward trajectory is left, the clear in-place turn whose rate (rad/s)
is nearest the goal's bearing (rad) is taken, and when none of those is clear either, the robot backs up at the escape speed, as
base_local_planner does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from lfhcp_data.evaluate.planners.base import Observation, goal_direction
from lfhcp_data.kernels.raycast import beam_angles
from lfhcp_data.kernels.sim.footprint import point_box_distance


@dataclass(frozen=True)
class DwaParameters:
    """BARN's DWA numbers (see the module notes; units m, s, rad)."""

    max_speed: float = 0.5
    min_speed: float = 0.1
    max_yaw_rate: float = 1.57
    min_in_place_yaw_rate: float = 0.314
    accel: float = 10.0
    yaw_accel: float = 20.0
    period: float = 0.05
    escape_speed: float = -0.5
    sim_time: float = 2.0
    sim_dt: float = 0.1
    v_samples: int = 6
    w_samples: int = 20
    path_scale: float = 0.75
    goal_scale: float = 1.0
    obstacle_scale: float = 0.1
    obstacle_range: float = 2.5
    footprint_length: float = 0.42
    footprint_width: float = 0.33
    padding: float = 0.1
    inflation_radius: float = 0.30
    cost_scaling: float = 10.0
    local_goal_m: float = 5.0
    beam_stride: int = 4


def dwa_planner(**parameters: Any) -> DwaPlanner:
    """The ``dwa`` planner, with any of :class:`DwaParameters` changed (``--planner-option max_speed=2``)."""
    return DwaPlanner(DwaParameters(**parameters))


class DwaPlanner:
    """Dynamic-window approach over the latest scan (see the module notes)."""

    def __init__(self, parameters: DwaParameters = DwaParameters()):
        self.p = parameters
        self._n = 0
        p = parameters
        self._times = np.arange(1, round(p.sim_time / p.sim_dt) + 1) * p.sim_dt  # (S,)
        self._hl = p.footprint_length / 2
        self._hw = p.footprint_width / 2
        self._reach = (
            max(p.max_speed, -p.escape_speed) * p.sim_time
            + np.hypot(self._hl, self._hw)
            + p.padding
            + p.inflation_radius
        )

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes (the planner keeps no state between steps)."""
        self._n = n_episodes

    def interventions(self) -> np.ndarray:
        """No safety check: zeros (B,)."""
        return np.zeros(self._n, dtype=np.int64)

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2); inactive episodes get (0, 0)."""
        out = np.zeros((len(observation.pose), 2))
        rows = np.flatnonzero(observation.active)
        if len(rows):
            direction = goal_direction(observation.pose[rows], observation.goal[rows]).astype(np.float64)
            distance = np.hypot(*(observation.goal[rows] - observation.pose[rows, :2]).T)
            points = self._points(observation.scan[rows])
            out[rows] = self._choose(points, observation.velocity[rows], direction, distance)
        return out

    def _points(self, scans: np.ndarray) -> list[np.ndarray]:
        """Obstacle points (P_b, 2) m in the robot frame of each scan (B, 720) m: every
        ``beam_stride``-th beam nearer than the obstacle range and the rollouts' reach."""
        stride = self.p.beam_stride
        ranges = scans[:, ::stride].astype(np.float64)
        angles = beam_angles(scans.shape[1])[::stride]
        near = ranges < min(self.p.obstacle_range, self._reach)
        return [
            np.column_stack([r * np.cos(a), r * np.sin(a)])
            for r, a in ((ranges[b, near[b]], angles[near[b]]) for b in range(len(scans)))
        ]

    def _rollouts(self, commands: np.ndarray) -> np.ndarray:
        """Robot-frame poses (B, C, S, 3) along commands (B, C, 2) held for the simulated times."""
        turn = commands[..., 1:2] * self._times
        chord = commands[..., 0:1] * self._times * np.sinc(turn / (2 * np.pi))
        return np.stack([chord * np.cos(turn / 2), chord * np.sin(turn / 2), turn], axis=-1)

    def _clearance(self, commands: np.ndarray, points: list[np.ndarray]) -> np.ndarray:
        """Smallest clearance (B, C) m of the padded footprint along each candidate's rollout: exact
        where it is below ``inflation_radius``, ``inf`` where it is surely above (nothing depends on it).

        Points of episode b: points[b] (P_b, 2) m, robot frame. A k-d tree gives each pose's nearest
        point; only poses whose centre is within the footprint's half diagonal plus that margin of
        one get the exact box distance, against the points in that reach.
        """
        poses = self._rollouts(commands)  # (B, C, S, 3)
        out = np.full(commands.shape[:2], np.inf)
        margin = self.p.padding + self.p.inflation_radius
        reach = np.hypot(self._hl, self._hw) + margin
        for b, cloud in enumerate(points):
            if not len(cloud):
                continue
            centre_gap, _ = cKDTree(cloud).query(poses[b, :, :, :2], distance_upper_bound=reach)
            near = np.isfinite(centre_gap)  # (C, S)
            gap = np.full(near.shape, np.inf)
            if near.any():
                exact = point_box_distance(
                    cloud[None, :, :], poses[b][near][:, None, :], self._hl, self._hw
                ).min(axis=1)
                gap[near] = exact
            out[b] = gap.min(axis=1)
        return out - self.p.padding

    def _choose(
        self, points: list[np.ndarray], velocity: np.ndarray, direction: np.ndarray, distance: np.ndarray
    ) -> np.ndarray:
        """The best command (B, 2) of the forward window, else an in-place turn, else the escape."""
        p, b = self.p, len(points)
        v_lo = np.maximum(p.min_speed, velocity[:, 0] - p.accel * p.period)
        v_hi = np.maximum(np.minimum(p.max_speed, velocity[:, 0] + p.accel * p.period), v_lo)
        w_lo = np.maximum(-p.max_yaw_rate, velocity[:, 1] - p.yaw_accel * p.period)
        w_hi = np.maximum(np.minimum(p.max_yaw_rate, velocity[:, 1] + p.yaw_accel * p.period), w_lo)
        frac_v = np.linspace(0, 1, p.v_samples)
        frac_w = np.linspace(0, 1, p.w_samples)
        v = (v_lo[:, None] + (v_hi - v_lo)[:, None] * frac_v)[:, :, None]
        w = (w_lo[:, None] + (w_hi - w_lo)[:, None] * frac_w)[:, None, :]
        forward = np.stack(np.broadcast_arrays(v, w), axis=-1).reshape(b, -1, 2)  # (B, C, 2)
        clearance = self._clearance(forward, points)
        end = self._rollouts(forward)[:, :, -1, :2]  # (B, C, 2)
        along = end @ direction[:, :, None]  # (B, C, 1)
        lateral = np.abs(end[..., 0] * direction[:, None, 1] - end[..., 1] * direction[:, None, 0])
        path = np.where(along[..., 0] >= 0, lateral, np.hypot(end[..., 0], end[..., 1]))
        local_goal = direction * np.minimum(p.local_goal_m, distance)[:, None]
        goal = np.hypot(*(end - local_goal[:, None, :]).transpose(2, 0, 1))
        occupancy = np.where(
            clearance <= p.inflation_radius, 252.0 * np.exp(-p.cost_scaling * clearance), 0.0
        )
        cost = p.path_scale * path + p.goal_scale * goal + p.obstacle_scale * occupancy
        cost = np.where(clearance > 0, cost, np.inf)
        best = cost.argmin(axis=1)
        command = forward[np.arange(b), best]
        stuck = ~np.isfinite(cost[np.arange(b), best])
        if stuck.any():
            command[stuck] = self._turn_or_escape(
                [points[i] for i in np.flatnonzero(stuck)], direction[stuck]
            )
        return command

    def _turn_or_escape(self, points: list[np.ndarray], direction: np.ndarray) -> np.ndarray:
        """In-place turns (B, 2) that face the goal best, or the straight escape where none is clear."""
        p, b = self.p, len(points)
        rates = np.linspace(-p.max_yaw_rate, p.max_yaw_rate, p.w_samples)
        rates = rates[np.abs(rates) >= p.min_in_place_yaw_rate]
        turns = np.stack(np.broadcast_arrays(0.0, rates), axis=-1)[None].repeat(b, axis=0)  # (B, R, 2)
        clear = self._clearance(turns, points) > 0
        bearing = np.arctan2(direction[:, 1], direction[:, 0])
        miss = np.abs(bearing[:, None] - rates[None])  # turn at about the bearing per second
        miss = np.where(clear, miss, np.inf)
        best = miss.argmin(axis=1)
        command = turns[np.arange(b), best]
        blocked = ~np.isfinite(miss[np.arange(b), best])
        command[blocked] = [p.escape_speed, 0.0]
        return command
