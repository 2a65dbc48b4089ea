"""What the sensor sees along a plan: scan poses, goal vectors and obstacle states at the scan steps.

Pure numpy. Poses and obstacles are in the window frame (robot frame of the base pose, plan starts
at the origin); a scan step ``n`` is plan step ``n`` at odometry time ``n / 50`` s.
"""

from __future__ import annotations

import numpy as np

from .bspline import ODOM_HZ, PLAN_STEPS


def scan_steps(scan_every: int = 5, plan_steps: int = PLAN_STEPS) -> np.ndarray:
    """Plan steps of the scans: 0, 5, ..., 230 (47 steps at the default 10 Hz), int64."""
    return np.arange(0, plan_steps, scan_every, dtype=np.int64)


def scan_poses(plan_pos: np.ndarray, plan_yaw: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Sensor poses (..., S, 3) x, y, yaw from plans (..., 233, 2) and yaws (..., 233) at steps (S,)."""
    return np.concatenate([plan_pos[..., steps, :], plan_yaw[..., steps, None]], axis=-1).astype(np.float64)


def goal_vectors(plan_pos: np.ndarray, plan_yaw: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Unit vectors (..., S, 2) from the robot to the plan's end, in the robot frame at each step.

    plan_pos (..., 233, 2), plan_yaw (..., 233). Where the robot is already at the end (closer than
    1 mm) the goal is straight ahead, (1, 0).
    """
    to_end = plan_pos[..., -1:, :] - plan_pos[..., steps, :]
    yaw = plan_yaw[..., steps]
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.stack([c * to_end[..., 0] + s * to_end[..., 1], -s * to_end[..., 0] + c * to_end[..., 1]], axis=-1)
    norm = np.linalg.norm(local, axis=-1, keepdims=True)
    ahead = np.broadcast_to(np.array([1.0, 0.0]), local.shape)
    return np.where(norm > 1e-3, local / np.maximum(norm, 1e-12), ahead)


def obstacle_states(
    origin: np.ndarray,
    t0: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    jerk: np.ndarray,
    steps: np.ndarray,
    odom_hz: int = ODOM_HZ,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (..., S, 2) of obstacles moving as S + V dt + A dt^2/2 + J dt^3/6.

    origin, velocity, acceleration, jerk (..., 2); t0 (...) s, the time the obstacle is at origin;
    steps (S,) plan steps, at time ``step / odom_hz``. NaN parameters give NaN states (empty slots).
    """
    dt = (steps / odom_hz)[None, :] - np.asarray(t0, np.float64)[..., None]  # (..., S)
    dt = dt[..., None]
    v, a, j = (np.asarray(x, np.float64)[..., None, :] for x in (velocity, acceleration, jerk))
    pos = np.asarray(origin, np.float64)[..., None, :] + dt * (v + dt * (a / 2 + dt * j / 6))
    vel = v + dt * (a + dt * j / 2)
    return pos, vel


def surely_seen(
    poses: np.ndarray, centres: np.ndarray, radii: np.ndarray, fov_deg: float, max_range: float, margin: float = 2e-3
) -> np.ndarray:
    """Sequences that certainly have a LiDAR return: (n,) bool, without casting a ray.

    poses (n, S, 3); centres (n, K, S, 2) with NaN for empty slots; radii (n, K). True where, at
    some scan, an obstacle's centre bearing lies inside the field of view and its surface is nearer
    than ``max_range - margin``: the beam nearest the centre direction (at most half a beam step
    away) then hits before max range; or the sensor is inside an obstacle (every beam reads 0).
    False means "maybe not": render to be sure.
    """
    rel = centres - poses[:, None, :, :2]
    dist = np.linalg.norm(rel, axis=-1)
    bearing = np.arctan2(rel[..., 1], rel[..., 0]) - poses[:, None, :, 2]
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    inside = np.abs(bearing) <= np.radians(fov_deg) / 2
    near = dist - radii[:, :, None] < max_range - margin
    enclosed = dist <= radii[:, :, None]
    return np.any((inside & near) | enclosed, axis=(1, 2))
