"""Open-space augmentation: fast, goal-directed windows rendered with no obstacles at all.

Public ``no_obst_augmentation``: a (v, omega) command has no direction of its own, so the
command direction is where the robot would point after turning at omega for 1 s, in the
robot's own frame: ``(v cos(omega * 1 s), v sin(omega * 1 s))`` (``velocity_to_euclidean_vector``
with theta = 0). The goal direction is ``calculate_correct_goal``: the vector from each plan
position to the plan's last position, rotated into the robot frame at that step (yaw relative
to the plan start), normalised; it is zero at the last step, which therefore never counts as
aligned. The public code tests every window, cosine > 0.9 on more than 90 % of the steps,
with no speed rule (a 0.7 m/s threshold is commented out); the paper adds mean speed above
0.9 m/s and says cosine >= 0.9, which is what is implemented.
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.scene import goal_vectors
from lfhcp_data.kernels.trajectories.params import TrajectoryParams


def goal_directions(plan_xy: np.ndarray, plan_yaw: np.ndarray) -> np.ndarray:
    """Unit vectors (T, 2) toward the plan's end, in the robot frame at each step (zero at the end).

    plan_xy: (T, 2) m, window frame; plan_yaw: (T,) rad relative to the plan start.
    """
    plan_xy = np.asarray(plan_xy, dtype=np.float64)
    plan_yaw = np.asarray(plan_yaw, dtype=np.float64)
    if plan_xy.ndim != 2 or plan_xy.shape[1] != 2 or plan_xy.shape[0] < 1:
        raise ValueError(f"plan_xy must have shape (T, 2), got {plan_xy.shape}")
    if plan_yaw.shape != plan_xy.shape[:1]:
        raise ValueError(f"plan_yaw must have shape ({plan_xy.shape[0]},), got {plan_yaw.shape}")
    return goal_vectors(plan_xy, plan_yaw, np.arange(len(plan_xy)), at_goal="zero")


def command_directions(cmd: np.ndarray, turn_horizon_s: float = 1.0) -> np.ndarray:
    """Robot-frame direction vectors (T, 2) of (v, omega) commands (T, 2): v (cos wh, sin wh)."""
    cmd = np.asarray(cmd, dtype=np.float64)
    if cmd.ndim != 2 or cmd.shape[1] != 2:
        raise ValueError(f"cmd must have shape (T, 2) as (v m/s, omega rad/s), got {cmd.shape}")
    turn = cmd[:, 1] * turn_horizon_s
    return cmd[:, :1] * np.stack([np.cos(turn), np.sin(turn)], axis=-1)


def aligned_fraction(
    cmd: np.ndarray, goal: np.ndarray, params: TrajectoryParams = TrajectoryParams()
) -> float:
    """Share of steps whose command direction has cosine >= open_space_min_cosine with the goal.

    cmd: (T, 2) (v m/s, omega rad/s); goal: (T, 2) goal vectors in the robot frame (any length).
    A zero command or zero goal has cosine 0.
    """
    direction = command_directions(cmd, params.open_space_turn_horizon_s)
    goal = np.asarray(goal, dtype=np.float64)
    if goal.shape != direction.shape:
        raise ValueError(f"goal must have shape {direction.shape}, got {goal.shape}")
    if direction.shape[0] == 0:
        raise ValueError("need at least one step")
    scale = np.linalg.norm(direction, axis=-1) * np.linalg.norm(goal, axis=-1)
    dot = np.einsum("ti,ti->t", direction, goal)
    cosine = np.divide(dot, scale, out=np.zeros_like(dot), where=scale > 0)
    return float(np.mean(cosine >= params.open_space_min_cosine))


def is_open_space(
    mean_speed: float,
    cmd: np.ndarray,
    goal: np.ndarray,
    params: TrajectoryParams = TrajectoryParams(),
) -> bool:
    """Whether a window qualifies for open-space augmentation (scans all at max range).

    mean_speed: the window's mean speed, m/s, must be > open_space_min_speed; cmd: (T, 2)
    (v, omega) at the plan steps; goal: (T, 2) robot-frame goal vectors (``goal_directions``).
    At least open_space_min_fraction of the steps must be aligned (``aligned_fraction``).
    """
    if not np.isfinite(mean_speed):
        raise ValueError(f"mean_speed must be finite, got {mean_speed!r}")
    fraction = aligned_fraction(cmd, goal, params)
    return bool(mean_speed > params.open_space_min_speed and fraction >= params.open_space_min_fraction)
