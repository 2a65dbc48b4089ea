"""What the sensor sees along a plan: scan poses, goal vectors and obstacle states at the scan steps.

Pure numpy. Poses and obstacles are in the window frame (robot frame of the base pose, plan starts
at the origin); a scan step ``n`` is plan step ``n`` at odometry time ``n / 50`` s.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from lfhcp_data.kernels.bspline import ODOM_HZ, PLAN_STEPS
from lfhcp_data.kernels.frames import to_robot_frame
from lfhcp_data.kernels.sensor import N_BEAMS


def scan_steps(scan_every: int = 5, plan_steps: int = PLAN_STEPS) -> np.ndarray:
    """Plan steps of the scans: 0, 5, ..., 230 (47 steps at the default 10 Hz), int64."""
    return np.arange(0, plan_steps, scan_every, dtype=np.int64)


def scan_poses(plan_pos: np.ndarray, plan_yaw: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Sensor poses (..., S, 3) x, y, yaw from plans (..., 233, 2) and yaws (..., 233) at steps (S,)."""
    return np.concatenate([plan_pos[..., steps, :], plan_yaw[..., steps, None]], axis=-1).astype(np.float64)


def goal_vectors(
    plan_pos: np.ndarray,
    plan_yaw: np.ndarray,
    steps: np.ndarray,
    *,
    at_goal: Literal["ahead", "zero"] = "ahead",
) -> np.ndarray:
    """Unit vectors (..., S, 2) from the robot to the plan's end, in the robot frame at each step.

    plan_pos (..., T, 2), plan_yaw (..., T) (T = 233 for a plan); steps (S,) indices into T. Where
    the robot is already at the end, ``at_goal`` decides: "ahead" (the dataset's goal input) gives
    (1, 0), straight ahead, wherever the end is closer than 1 mm; "zero" (the open-space test,
    ``trajectories.goal_directions``) gives (0, 0) only where it is exactly 0 away.
    """
    to_end = plan_pos[..., -1:, :] - plan_pos[..., steps, :]
    local = np.stack(to_robot_frame(to_end[..., 0], to_end[..., 1], plan_yaw[..., steps]), axis=-1)
    norm = np.linalg.norm(local, axis=-1, keepdims=True)
    if at_goal == "zero":
        return np.divide(local, norm, out=np.zeros_like(local), where=norm > 0)
    if at_goal != "ahead":
        raise ValueError(f"at_goal must be 'ahead' or 'zero', got {at_goal!r}")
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
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    fov_deg: float,
    max_range: float,
    margin: float = 2e-3,
    n_beams: int = N_BEAMS,
) -> np.ndarray:
    """Sequences that certainly have a LiDAR return: (n,) bool, without casting a ray.

    poses (n, S, 3); centres (n, K, S, 2) with NaN for empty slots; radii (n, K); the scan has
    ``n_beams`` beams over ``fov_deg`` (``raycast.beam_angles``). True where, at some scan, an
    obstacle's centre bearing lies inside the field of view, so that the beam nearest the centre
    direction is at most half a beam step ``h`` away from it, and a beam that far off the centre
    still hits the circle nearer than ``max_range - margin``: its lateral miss ``dist sin h`` is
    below the radius and its range ``dist cos h - sqrt(r^2 - (dist sin h)^2)`` (the worst case over
    offsets up to ``h``) below that bound; or the sensor is inside an obstacle by more than
    ``margin`` (every beam reads 0). Other obstacles can only shorten that beam's range. False means
    "maybe not": render to be sure. The margins absorb the rounding of the renderer's own geometry,
    of float32 ranges and of the millimetre quantisation, so a True is never contradicted by the
    rendered, quantised scans; for a small obstacle far away (1 cm at 4.9 m) no beam need hit it.
    """
    half = np.radians(fov_deg) / 2
    # Half a beam step, widened a little for the bearing's rounding against the renderer's.
    offset = half / (n_beams - 1) * (1 + 1e-6)
    rel = centres - poses[:, None, :, :2]
    dist = np.linalg.norm(rel, axis=-1)
    bearing = np.arctan2(rel[..., 1], rel[..., 0]) - poses[:, None, :, 2]
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    inside = np.abs(bearing) <= half
    r = radii[:, :, None]
    lateral = dist * np.sin(offset)
    with np.errstate(invalid="ignore"):
        beam_range = dist * np.cos(offset) - np.sqrt(r * r - lateral * lateral)
    hit = (lateral < r - 1e-6) & (beam_range < max_range - margin)
    enclosed = dist <= r - margin
    return np.any((inside & hit) | enclosed, axis=(1, 2))
