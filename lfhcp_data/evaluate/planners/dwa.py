"""The ``dwa`` baseline: move_base's DWA as the BARN Challenge configures it, on the LiDAR scan.

BARN's baseline is move_base with ``base_local_planner/TrajectoryPlannerROS`` and ``dwa: true``
(``Saadmaghani/nav_competition_icra2022``, ``jackal_helper/launch/move_base_DWA.launch`` line 16,
``jackal_helper/configs/params/base_local_planner_params.yaml`` line 39). That repository's
``res/dwa_db_60x3_out.txt`` are the Gazebo runs of this configuration on DynaBARN. This module
follows its ``TrajectoryPlanner`` (``ros-planning/navigation`` noetic-devel,
``base_local_planner/src/trajectory_planner.cpp``, cited as tp.cpp below) for B lockstep episodes.

Each control step, per episode:

- Velocity window (tp.cpp 543-561): ``vx`` in ``[max(min_vel_x, v - acc_lim_x T),
  max(min(max_vel_x, d_goal / sim_time, v + acc_lim_x T), min_vel_x)]`` and ``omega`` in
  ``[max(min_vel_theta, w - acc_lim_theta T), min(max_vel_theta, w + acc_lim_theta T)]``, T = the
  sim period 1 / controller_frequency (``trajectory_planner_ros.cpp`` 146-161), (v, w) the
  measured velocity.
- Samples (tp.cpp 564-615): ``vx_samples`` speeds evenly over the window, each with omega = 0 and
  then ``vtheta_samples - 1`` rates from the window's low end in steps of (high - low) /
  (vtheta_samples - 1) (the high end itself is never sampled, as in tp.cpp 602-613); then
  ``vtheta_samples`` in-place turns, each rate at least ``min_in_place_vel_theta`` in size
  (tp.cpp 648-698).
- Rollouts: the command held for ``sim_time`` s on its exact arc (tp.cpp 348-356 ramps from the
  measured velocity over 0.01-0.02 s steps; inside the window that ramp lasts at most T = 0.05 s).
- Costmap (costmap_2d): the scan's points nearer than ``obstacle_range`` mark cells of a
  ``resolution`` grid (``obstacle_layer.cpp`` 394); each cell's cost follows its distance d to the
  nearest marked cell (``inflation_layer.h`` ``computeCost``, lines 104-119): 254 (lethal) at
  d = 0, 253 (inscribed) for d <= the padded footprint's inscribed radius, 252 exp(-k (d - r_in))
  up to ``inflation_radius``, 0 beyond; k = ``cost_scaling_factor`` (``InflationPlugin.cfg``
  line 8: 10).
- Obstacle cost (tp.cpp 277-307, ``costmap_model.cpp`` 72-143): a rollout whose padded footprint
  outline covers a lethal cell is invalid; otherwise its cost is the largest cost under the outline
  or the centre along the rollout.
- Path and goal distance (tp.cpp 329-341; ``map_grid.cpp`` 103-121, 209-251): at the rollout's end,
  the 4-connected (|dx| + |dy|, odom axes) distance to the global plan and to the local goal, the
  last plan point inside the ``width`` x ``height`` rolling window. The global plan is the straight
  line from the robot to the goal, replanned every step (move_base_params.yaml line 6:
  planner_frequency 20 Hz = the control rate), as ``goal_direction`` assumes.
- Score (tp.cpp 363-369, meter_scoring: ``trajectory_planner_ros.cpp`` 196-200): ``pdist_scale
  path + gdist_scale goal + occdist_scale obstacle``; the cheapest valid forward sample wins
  (first on ties); an in-place turn replaces it when it costs no more, its ``heading_lookahead``
  point is nearer the local goal and that side is not marked stuck (tp.cpp 664-695).
- Oscillation flags and escape (tp.cpp 700-902): a turn in place that repeats its side marks it
  stuck until the robot has moved ``oscillation_reset_dist``. With no valid trajectory the robot
  backs up straight at ``escape_vel`` without checking it ("we'll allow moving backwards slowly
  even when the static map shows it as blocked", tp.cpp 865), and while escaping only in-place turns
  are sampled, until it has moved ``escape_reset_dist`` or turned ``escape_reset_theta``. The
  configuration asks for this blind back-up (escape_vel -0.5, base_local_planner_params.yaml line
  15); ``escape_vel=0`` stops instead.

Numbers: :data:`PROFILES` (``dynabarn``, the default: the configuration above; ``barn``: the BARN
Challenge's own, ``Daffan/the-barn-challenge`` same file, 0.5 m/s). What differs from move_base:
the costmap holds the latest scan only (no memory of earlier scans, no raytrace clearing); the
path and goal distances ignore obstacles (move_base's wavefront goes around lethal and inscribed
cells and rejects a rollout that ends where the plan cannot be reached, which also means move_base's
recovery behaviours, triggered when no command is found for controller_patience 15 s, never run
here and are left out); rollouts are checked every ``check_spacing`` m or ``check_angle`` rad
instead of every sim_granularity 0.02 m, and the outline is sampled every ``resolution`` instead of
rasterised; the goal tolerance and the final turn to the goal's yaw are the evaluation's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners.base import Observation
from lfhcp_data.kernels.raycast import beam_angles
from lfhcp_data.kernels.sim.kinematics import wrap_angle

LETHAL, INSCRIBED = 254.0, 253.0  # costmap_2d cost_values.h lines 43-44


@dataclass(frozen=True)
class DwaConfig:
    """TrajectoryPlannerROS and costmap numbers (units m, s, rad); defaults: the ``dynabarn`` profile.

    Sources (``Saadmaghani/nav_competition_icra2022``, ``jackal_helper/configs/params/``):
    base_local_planner_params.yaml lines 4-5 (acc_lim_*), 7-8 (max/min_vel_x), 10-12 (theta
    limits), 15 (escape_vel), 23-28 (sim_time, granularities, samples, controller_frequency), 32-34
    (occdist, pdist, gdist scales), 36 (heading_lookahead), 44-46 (oscillation and escape resets);
    costmap_common_params.yaml lines 6 (obstacle_range), 13-14 (footprint 0.42 x 0.33 m, padding),
    25 (inflation_radius); odom_nav_params/local_costmap_params.yaml lines 6-8 (10 x 10 m,
    resolution). cost_scaling_factor: costmap_2d's default (``InflationPlugin.cfg`` line 8).
    check_spacing and check_angle (ours): the rollouts' collision-check steps.
    """

    acc_lim_x: float = 10.0
    acc_lim_theta: float = 20.0
    max_vel_x: float = 2.0
    min_vel_x: float = 0.1
    max_vel_theta: float = 3.14
    min_vel_theta: float = -3.14
    min_in_place_vel_theta: float = 0.314
    escape_vel: float = -0.5
    sim_time: float = 2.0
    vx_samples: int = 12
    vtheta_samples: int = 40
    controller_frequency: float = 20.0
    occdist_scale: float = 0.1
    pdist_scale: float = 0.75
    gdist_scale: float = 1.0
    heading_lookahead: float = 0.325
    oscillation_reset_dist: float = 0.05
    escape_reset_dist: float = 0.1
    escape_reset_theta: float = 0.1
    obstacle_range: float = 2.5
    footprint_length: float = 0.42
    footprint_width: float = 0.33
    footprint_padding: float = 0.1
    inflation_radius: float = 0.30
    cost_scaling_factor: float = 10.0
    local_costmap_size: float = 10.0
    resolution: float = 0.05
    check_spacing: float = 0.2
    check_angle: float = 0.3
    outline_spacing: float = 0.1

    @property
    def half_length(self) -> float:
        """Half the padded footprint along the heading (m)."""
        return self.footprint_length / 2 + self.footprint_padding

    @property
    def half_width(self) -> float:
        """Half the padded footprint across the heading (m): also its inscribed radius."""
        return self.footprint_width / 2 + self.footprint_padding


#: The numbers of each named configuration: ``dynabarn`` (Saadmaghani/nav_competition_icra2022,
#: the runs of res/dwa_db_60x3_out.txt) and ``barn`` (Daffan/the-barn-challenge,
#: base_local_planner_params.yaml lines 7, 10-11, 26-27: 0.5 m/s, 1.57 rad/s, 6 x 20 samples).
PROFILES: dict[str, DwaConfig] = {
    "dynabarn": DwaConfig(),
    "barn": DwaConfig(
        max_vel_x=0.5, max_vel_theta=1.57, min_vel_theta=-1.57, vx_samples=6, vtheta_samples=20
    ),
}


def dwa_planner(profile: str = "dynabarn", **options: Any) -> DwaPlanner:
    """The ``dwa`` planner: a profile of :data:`PROFILES` with any :class:`DwaConfig` number changed
    (``--planner-option dwa:profile=barn``, ``--planner-option dwa:max_vel_x=1``)."""
    if profile not in PROFILES:
        raise InputError("dwa", "profile", f"no profile {profile!r}", f"give one of {', '.join(PROFILES)}")
    unknown = sorted(set(options) - {f.name for f in fields(DwaConfig)})
    if unknown:
        raise TypeError(f"dwa takes no option {', '.join(unknown)}")
    config = replace(PROFILES[profile], **options)
    if config.vx_samples < 1 or config.vtheta_samples < 2:
        raise InputError("dwa", "vx_samples", "needs vx_samples >= 1 and vtheta_samples >= 2", "raise them")
    return DwaPlanner(config)


def velocity_window(config: DwaConfig, velocity: np.ndarray, goal_distance: np.ndarray) -> np.ndarray:
    """The dynamic window (B, 4): vx low, vx high, omega low, omega high, for measured velocities
    (B, 2) and distances to the final goal (B,) m (tp.cpp 543-554)."""
    c = config
    period = 1.0 / c.controller_frequency
    v, w = velocity[:, 0], velocity[:, 1]
    top = np.minimum(c.max_vel_x, goal_distance / c.sim_time)
    v_hi = np.maximum(np.minimum(top, v + c.acc_lim_x * period), c.min_vel_x)
    v_lo = np.maximum(c.min_vel_x, v - c.acc_lim_x * period)
    w_hi = np.minimum(c.max_vel_theta, w + c.acc_lim_theta * period)
    w_lo = np.maximum(c.min_vel_theta, w - c.acc_lim_theta * period)
    return np.stack([v_lo, v_hi, w_lo, w_hi], axis=-1)


def sample_commands(config: DwaConfig, window: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled commands of windows (B, 4) in createTrajectories' order: forward (B, F, 2),
    F = vx_samples x vtheta_samples; in-place (B, R, 2), R = vtheta_samples, with the unlimited rates
    (B, R) that decide their side and eligibility (tp.cpp 564-615, 648-662)."""
    c = config
    nv, nw = c.vx_samples, c.vtheta_samples
    v_lo, v_hi, w_lo, w_hi = window.T
    dv = (v_hi - v_lo) / max(nv - 1, 1)
    dw = (w_hi - w_lo) / (nw - 1)
    vx = v_lo[:, None] + dv[:, None] * np.arange(nv)  # (B, nv)
    rates = w_lo[:, None] + dw[:, None] * np.arange(nw)  # (B, nw)
    forward_w = np.concatenate([np.zeros_like(rates[:, :1]), rates[:, :-1]], axis=1)  # 0 first, no top
    forward = np.stack(np.broadcast_arrays(vx[:, :, None], forward_w[:, None, :]), axis=-1)
    limited = np.where(
        rates > 0, np.maximum(rates, c.min_in_place_vel_theta), np.minimum(rates, -c.min_in_place_vel_theta)
    )
    in_place = np.stack([np.zeros_like(limited), limited], axis=-1)
    return forward.reshape(len(window), nv * nw, 2), in_place, rates


def inflation_cost(config: DwaConfig, distance: np.ndarray) -> np.ndarray:
    """costmap_2d's cell cost (same shape) at distances (any shape) m from the nearest obstacle cell
    (``inflation_layer.h`` lines 104-119; beyond ``inflation_radius`` a cell stays free, 0)."""
    c = config
    decay = np.floor(252.0 * np.exp(-c.cost_scaling_factor * (distance - c.half_width)))
    cost = np.where(distance <= c.inflation_radius + 1e-9, decay, 0.0)
    cost = np.where(distance <= c.half_width + 1e-9, INSCRIBED, cost)
    return np.where(distance <= 0.0, LETHAL, cost)


def l1_to_segment(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """|dx| + |dy| distances (B, C) from points (B, C, 2) to segments start (B, 2) -> end (B, 2).

    The distance along the segment is convex and piecewise linear, so its minimum lies at an end or
    where one coordinate of the difference crosses 0.
    """
    a = start[:, None, :] - point  # (B, C, 2)
    d = (end - start)[:, None, :]
    safe = np.where(d == 0, 1.0, d)
    crossings = np.clip(np.where(d == 0, 0.0, -a / safe), 0.0, 1.0)  # (B, C, 2)
    ts = np.concatenate([np.zeros_like(a[..., :1]), np.ones_like(a[..., :1]), crossings], axis=-1)
    gaps = np.abs(a[..., None, :] + ts[..., :, None] * d[..., None, :]).sum(axis=-1)  # (B, C, 4)
    return gaps.min(axis=-1)


def local_goal(position: np.ndarray, goal: np.ndarray, half_size: float) -> np.ndarray:
    """Local goals (B, 2): where the straight plan from positions (B, 2) to goals (B, 2) leaves the
    rolling window of half size ``half_size`` m about each robot (odom axes), or the goal inside it."""
    delta = goal - position
    reach = np.abs(delta).max(axis=1)
    scale = np.where(reach > half_size, half_size / np.where(reach > 0, reach, 1.0), 1.0)
    return position + delta * scale[:, None]


class DwaPlanner:
    """move_base's DWA over the latest scan, B episodes in lockstep (see the module notes)."""

    def __init__(self, config: DwaConfig = DwaConfig()):
        self.c = c = config
        steps = max(c.max_vel_x, abs(c.escape_vel)) * c.sim_time / c.check_spacing
        turns = max(c.max_vel_theta, -c.min_vel_theta) * c.sim_time / c.check_angle
        self._times = np.linspace(0.0, c.sim_time, max(2, math.ceil(max(steps, turns)) + 1))  # (S,)
        self._outline = _outline(c.half_length, c.half_width, c.outline_spacing)  # (M, 2)
        self._circum = math.hypot(c.half_length, c.half_width)
        cells = math.ceil((c.obstacle_range + self._circum + c.inflation_radius) / c.resolution) + 2
        self._cells = cells  # the grid is 2 cells x 2 cells about the scan's position
        self.reset(0)

    def reset(self, n_episodes: int) -> None:
        """Start ``n_episodes`` episodes: no costmap, no oscillation or escape state."""
        self._n = n_episodes
        self._distance = np.full((n_episodes, 2 * self._cells, 2 * self._cells), np.inf, np.float32)
        self._origin = np.zeros((n_episodes, 2))
        self._marked = np.zeros(n_episodes, bool)
        self._escaping = np.zeros(n_episodes, bool)
        self._escape_pose = np.zeros((n_episodes, 3))
        self._prev = np.zeros((n_episodes, 2))
        self._rotating = np.zeros((n_episodes, 2), bool)  # left, right
        self._stuck = np.zeros((n_episodes, 2), bool)  # left, right

    def interventions(self) -> np.ndarray:
        """No safety check: zeros (B,)."""
        return np.zeros(self._n, dtype=np.int64)

    def act(self, observation: Observation) -> np.ndarray:
        """Commands (B, 2) v (m/s), omega (rad/s) for the active episodes (zeros for the others)."""
        out = np.zeros((len(observation.pose), 2))
        rows = np.flatnonzero(observation.active)
        if len(rows) == 0:
            return out
        pose = observation.pose[rows].astype(np.float64)
        fresh = np.full(len(rows), observation.scan_is_new) | ~self._marked[rows]
        if fresh.any():
            self._mark(rows[fresh], observation.scan[rows[fresh]], pose[fresh])
        out[rows] = self._choose(
            rows, pose, observation.velocity[rows].astype(np.float64), observation.goal[rows]
        )
        return out

    def _mark(self, rows: np.ndarray, scans: np.ndarray, pose: np.ndarray) -> None:
        """Rebuild the costmaps of episodes ``rows`` from their scans (B, 720) m taken at poses (B, 3):
        distances (B, H, W) m from each cell to the nearest marked cell, odom axes."""
        c, n = self.c, 2 * self._cells
        angles = beam_angles(scans.shape[1])[None, :] + pose[:, 2:3]
        ranges = scans.astype(np.float64)
        hit = np.isfinite(ranges) & (ranges < c.obstacle_range)
        self._origin[rows] = pose[:, :2] - self._cells * c.resolution
        self._marked[rows] = True
        for k, row in enumerate(rows):
            r, a = ranges[k, hit[k]], angles[k, hit[k]]
            free = np.ones((n, n), bool)
            ix = np.floor((r * np.cos(a) + pose[k, 0] - self._origin[row, 0]) / c.resolution).astype(int)
            iy = np.floor((r * np.sin(a) + pose[k, 1] - self._origin[row, 1]) / c.resolution).astype(int)
            free[iy, ix] = False
            if free.all():
                self._distance[row] = np.inf
            else:
                self._distance[row] = distance_transform_edt(free) * c.resolution
                self._distance[row, [0, -1], :] = np.inf  # the ring that off-grid points read
                self._distance[row, :, [0, -1]] = np.inf

    def _lookup(self, rows: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distances (B, ...) m to the nearest marked cell at world points x, y (B, ...) of episodes
        ``rows`` (B,); points off the grid read its border ring, which is ``inf``."""
        n = 2 * self._cells
        shape = (len(rows),) + (1,) * (x.ndim - 1)
        scale = np.float32(1.0 / self.c.resolution)
        origin = self._origin[rows].astype(np.float32)
        ix = np.clip(((x - origin[:, 0].reshape(shape)) * scale).astype(np.int64), 0, n - 1)
        iy = np.clip(((y - origin[:, 1].reshape(shape)) * scale).astype(np.int64), 0, n - 1)
        return self._distance.reshape(-1)[(rows.reshape(shape) * n + iy) * n + ix]

    def _score(
        self,
        rows: np.ndarray,
        pose: np.ndarray,
        speeds: np.ndarray,
        rates: np.ndarray,
        plan: tuple[np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every pair of speeds (B, V) and rates (B, W) from poses (B, 3), speed-major: validity
        (B, V W), cost (B, V W) and end poses (B, V W, 3).

        A rollout is checked at the check times. The arc per unit speed depends on the rate only, so
        it is computed once per rate. A pose whose centre is farther from every marked cell than the
        footprint's circumradius plus ``inflation_radius`` costs 0 without sampling its outline.
        """
        c = self.c
        t = self._times.astype(np.float32)
        turn = rates.astype(np.float32)[:, :, None] * t  # (B, W, S)
        along = t * np.sinc(turn / np.float32(2 * np.pi))  # arc chord per unit speed
        yaw = pose[:, 2].astype(np.float32)[:, None, None]
        heading = yaw + turn
        mid = yaw + turn / 2
        step_x, step_y = along * np.cos(mid), along * np.sin(mid)  # (B, W, S), world axes
        v = speeds.astype(np.float32)[:, :, None, None]
        x = pose[:, 0].astype(np.float32)[:, None, None, None] + v * step_x[:, None]  # (B, V, W, S)
        y = pose[:, 1].astype(np.float32)[:, None, None, None] + v * step_y[:, None]
        centre = self._lookup(rows, x, y)
        occupancy = inflation_cost(c, centre)
        lethal = centre <= c.half_width - c.resolution  # a marked cell inside the footprint
        near = (centre <= self._circum + c.inflation_radius + c.resolution) & ~lethal
        if near.any():
            b, i, j, k = np.nonzero(near)
            cos, sin = np.cos(heading[b, j, k])[:, None], np.sin(heading[b, j, k])[:, None]
            ox, oy = self._outline[:, 0], self._outline[:, 1]
            px = x[b, i, j, k][:, None] + cos * ox - sin * oy  # (N, M)
            py = y[b, i, j, k][:, None] + sin * ox + cos * oy
            outline = self._lookup(rows[b], px, py).min(axis=1)  # (N,)
            lethal[b, i, j, k] = outline <= 0.0
            occupancy[b, i, j, k] = np.maximum(occupancy[b, i, j, k], inflation_cost(c, outline))
        n, count = len(rows), speeds.shape[1] * rates.shape[1]
        end_heading = np.broadcast_to(heading[:, None, :, -1], x.shape[:3])
        end = np.stack([x[..., -1], y[..., -1], wrap_angle(end_heading)], axis=-1).reshape(n, count, 3)
        start, goal = plan
        path = l1_to_segment(end[..., :2], start, goal)
        to_goal = np.abs(end[..., :2] - goal[:, None, :]).sum(axis=-1)
        worst = occupancy.max(axis=3).reshape(n, count)
        cost = c.pdist_scale * path + c.gdist_scale * to_goal + c.occdist_scale * worst
        valid: np.ndarray = ~lethal.any(axis=3).reshape(n, count)
        return valid, cost, end

    def _choose(
        self, rows: np.ndarray, pose: np.ndarray, velocity: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        """createTrajectories for episodes ``rows`` (tp.cpp 536-904): commands (B, 2)."""
        c, n = self.c, len(rows)
        plan = (pose[:, :2], local_goal(pose[:, :2], goal, c.local_costmap_size / 2))
        window = velocity_window(c, velocity, np.hypot(*(goal - pose[:, :2]).T))
        forward, in_place, rates = sample_commands(c, window)
        escaping = self._escaping[rows]
        speeds = forward[:, :: c.vtheta_samples, 0]  # (B, vx_samples)
        valid, cost, _ = self._score(rows, pose, speeds, forward[:, : c.vtheta_samples, 1], plan)
        cost = np.where(valid & ~escaping[:, None], cost, np.inf)
        pick = cost.argmin(axis=1)
        best_cost = cost[np.arange(n), pick]
        has_best = np.isfinite(best_cost)
        command = np.where(has_best[:, None], forward[np.arange(n), pick], 0.0)

        turn_valid, turn_cost, turn_end = self._score(rows, pose, np.zeros((n, 1)), in_place[..., 1], plan)
        ahead = turn_end[..., :2] + c.heading_lookahead * np.stack(
            [np.cos(turn_end[..., 2]), np.sin(turn_end[..., 2])], -1
        )
        ahead_goal = np.abs(ahead - plan[1][:, None, :]).sum(axis=-1)  # (B, R)
        heading_dist = np.full(n, np.inf)
        step = (window[:, 3] - window[:, 2]) / (c.vtheta_samples - 1)
        stuck_left, stuck_right = self._stuck[rows, 0], self._stuck[rows, 1]
        for j in range(c.vtheta_samples):
            s = rates[:, j]
            ok = turn_valid[:, j] & ((turn_cost[:, j] <= best_cost) | ~has_best) & ((s > step) | (s < -step))
            ok &= ahead_goal[:, j] < heading_dist
            take = ok & (((s < 0) & ~stuck_left) | ((s > 0) & ~stuck_right))  # as tp.cpp 680-691
            command[take] = in_place[take, j]
            best_cost = np.where(take, turn_cost[:, j], best_cost)
            heading_dist = np.where(take, ahead_goal[:, j], heading_dist)
            has_best |= take

        self._update_flags(rows, pose, command, has_best)
        command[~has_best] = [c.escape_vel, 0.0]
        return command

    def _update_flags(
        self, rows: np.ndarray, pose: np.ndarray, command: np.ndarray, found: np.ndarray
    ) -> None:
        """Oscillation and escape flags after the choice (tp.cpp 700-747, 870-895)."""
        c = self.c
        rotating, stuck, prev = self._rotating[rows], self._stuck[rows], self._prev[rows]
        turning = found & ~(command[:, 0] > 0)
        right, left = turning & (command[:, 1] < 0), turning & (command[:, 1] > 0)
        stuck[:, 1] |= right & rotating[:, 1]
        rotating[:, 1] |= right
        stuck[:, 0] |= left & rotating[:, 0]
        rotating[:, 0] |= left
        prev[turning] = pose[turning, :2]
        moved = np.hypot(*(pose[:, :2] - prev).T) > c.oscillation_reset_dist
        rotating[moved] = False
        stuck[moved] = False
        escaping, escape = self._escaping[rows], self._escape_pose[rows]
        start = ~found & ~escaping
        escape[start] = pose[start]
        escaping |= start
        away = np.hypot(*(pose[:, :2] - escape[:, :2]).T) > c.escape_reset_dist
        away |= np.abs(wrap_angle(pose[:, 2] - escape[:, 2])) > c.escape_reset_theta
        escaping &= ~away
        self._rotating[rows], self._stuck[rows], self._prev[rows] = rotating, stuck, prev
        self._escaping[rows], self._escape_pose[rows] = escaping, escape


def _outline(half_length: float, half_width: float, spacing: float) -> np.ndarray:
    """Points (M, 2) m along a box's outline (robot frame), its corners included, at most ``spacing`` apart."""
    corners = np.array(
        [
            [half_length, half_width],
            [-half_length, half_width],
            [-half_length, -half_width],
            [half_length, -half_width],
        ]
    )
    points = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        count = max(1, math.ceil(np.hypot(*(b - a)) / spacing))
        points.append(a + (b - a) * (np.arange(count) / count)[:, None])
    return np.concatenate(points)
