"""The four coverage components of an obstacle seen from the robot (docs/method.md section 8).

Frames: the window frame has x forward and y to the left of the robot at the plan start, angles
counter-clockwise; the robot frame at a step is the window frame rotated by the robot's yaw and
moved to its position (the renderer's convention: x ahead, y left, the scan sweeping -135 ... +135
degrees counter-clockwise). Angles are reported in degrees in (-180, 180].
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.frames import to_robot_frame_cs


def _wrap_degrees(angle: np.ndarray) -> np.ndarray:
    """Degrees from atan2 ([-180, 180]) mapped into (-180, 180]: -180 becomes 180."""
    return np.where(angle <= -180.0, 180.0, angle)


def obstacle_components(
    robot_pose: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_vel: np.ndarray,
    radius: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """r, theta, s, psi of obstacles relative to the robot, all float64 of the broadcast shape (...).

    robot_pose (..., 3): robot x, y (m) and yaw (rad) in the window frame; obstacle_pos (..., 2)
    and obstacle_vel (..., 2): obstacle centre (m) and velocity (m/s) in the window frame; radius:
    obstacle radius (m), broadcastable to (...). The leading shapes broadcast, so poses (n, 1, T, 3)
    go with obstacles (n, K, T, 2) and radii (n, K, 1).

    - r: centre distance minus radius (m); negative when the robot is inside the obstacle.
    - theta: bearing of the obstacle centre in the robot frame (deg): 0 straight ahead, +90 left.
    - s: obstacle speed |v| (m/s).
    - psi: direction of the obstacle's velocity in the robot frame (deg): 0 moving the way the
      robot faces, +90 moving to the robot's left; 0 or 180 for a standing obstacle (the sign of
      a zero), whose s = 0 is out of the paper's bounds anyway.

    NaN in the inputs (empty obstacle slots) gives NaN out.
    """
    pose = np.asarray(robot_pose, dtype=np.float64)
    pos = np.asarray(obstacle_pos, dtype=np.float64)
    vel = np.asarray(obstacle_vel, dtype=np.float64)
    rad = np.asarray(radius, dtype=np.float64)
    for name, array, width in (("robot_pose", pose, 3), ("obstacle_pos", pos, 2), ("obstacle_vel", vel, 2)):
        if array.ndim == 0 or array.shape[-1] != width:
            raise ValueError(f"{name} must have shape (..., {width}), got {array.shape}")
    try:
        np.broadcast_shapes(pose.shape[:-1], pos.shape[:-1], vel.shape[:-1], rad.shape)
    except ValueError:
        raise ValueError(
            "robot_pose (..., 3), obstacle_pos (..., 2), obstacle_vel (..., 2) and radius (...) must "
            f"broadcast; got leading shapes {pose.shape[:-1]}, {pos.shape[:-1]}, {vel.shape[:-1]}, "
            f"{rad.shape} (insert an obstacle axis in the poses: pose[:, None])"
        ) from None

    cos_yaw, sin_yaw = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    dx, dy = pos[..., 0] - pose[..., 0], pos[..., 1] - pose[..., 1]
    vx, vy = vel[..., 0], vel[..., 1]
    # window frame -> robot frame: rotate by -yaw
    ahead, left = to_robot_frame_cs(dx, dy, cos_yaw, sin_yaw)
    v_ahead, v_left = to_robot_frame_cs(vx, vy, cos_yaw, sin_yaw)

    r = np.sqrt(dx * dx + dy * dy) - rad  # not np.hypot: slower, and metres never overflow
    theta = _wrap_degrees(np.degrees(np.arctan2(left, ahead)))
    s = np.sqrt(vx * vx + vy * vy)
    psi = _wrap_degrees(np.degrees(np.arctan2(v_left, v_ahead)))
    shape = np.broadcast_shapes(r.shape, s.shape, psi.shape)
    r, theta, s, psi = (
        np.asarray(x) if x.shape == shape else np.broadcast_to(x, shape).copy() for x in (r, theta, s, psi)
    )
    return r, theta, s, psi


def shift_bearings(components: np.ndarray, yaw_deg: np.ndarray | float) -> np.ndarray:
    """The components (..., 4) r, theta, s, psi with theta and psi turned by -yaw_deg, float64 (..., 4).

    yaw_deg broadcasts against the leading shape (...). Both angles become ``angle - yaw_deg``
    wrapped into (-180, 180]; r and s are unchanged; NaN stays NaN. With yaw_deg the world yaw of a
    window's base pose this gives the bearings and headings the public code's coverage inputs
    carried (``LfD_2D/render_demo_2D_mpi.py:317-321`` saves the robot's world yaw ``sd_psi``
    before the base yaw is removed): a diagnostic, not the robot frame.
    """
    comp = np.array(components, dtype=np.float64)
    if comp.ndim == 0 or comp.shape[-1] != 4:
        raise ValueError(f"components must have shape (..., 4) (r, theta, s, psi), got {comp.shape}")
    yaw = np.asarray(yaw_deg, dtype=np.float64)
    for column in (1, 3):
        turned = np.mod(comp[..., column] - yaw, 360.0)
        comp[..., column] = np.where(turned > 180.0, turned - 360.0, turned)
    return comp


def pair_components(components: np.ndarray) -> np.ndarray:
    """(r, theta) of the two nearest obstacles at each step, for the multi-obstacle coverage.

    components (..., K, 4): r, theta, s, psi of K obstacle slots at each step (the last axis as
    `COMPONENTS`), NaN for an absent slot. Returns (..., 4) float64: r_near, theta_near, r_far,
    theta_far, where near is the present obstacle with the smallest r (ties: lower slot first)
    and far the next; all NaN at a step with fewer than two obstacles whose r and theta are finite.
    Steps keep their place, so the same sample ids apply to the output rows.
    """
    comp = np.asarray(components, dtype=np.float64)
    if comp.ndim < 2 or comp.shape[-1] != 4:
        raise ValueError(
            f"components must have shape (..., K, 4) (r, theta, s, psi per slot), got {comp.shape}"
        )
    out = np.full(comp.shape[:-2] + (4,), np.nan)
    if comp.shape[-2] < 2:
        return out
    r, theta = comp[..., 0], comp[..., 1]
    present = np.isfinite(r) & np.isfinite(theta)
    key = np.where(present, r, np.inf)
    nearest = np.argsort(key, axis=-1, kind="stable")[..., :2]  # (..., 2)
    two = np.take_along_axis(present, nearest, axis=-1).all(axis=-1)  # (...)
    r2 = np.take_along_axis(r, nearest, axis=-1)
    theta2 = np.take_along_axis(theta, nearest, axis=-1)
    pairs = np.stack([r2[..., 0], theta2[..., 0], r2[..., 1], theta2[..., 1]], axis=-1)
    out[two] = pairs[two]
    return out
