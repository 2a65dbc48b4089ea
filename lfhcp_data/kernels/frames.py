"""Rigid-body frame conventions: quaternions are (x, y, z, w), world frame in, robot frame out.

In the plane, the robot frame of a pose (x, y, yaw) has x ahead and y to the left; a vector
(dx, dy) in the window (or world) frame is rotated by -yaw into it (:func:`to_robot_frame`).
"""

from __future__ import annotations

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (..., 4) in x, y, z, w order: shape (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.stack(
        [
            1 - 2 * (yy + zz),
            2 * (xy - wz),
            2 * (xz + wy),
            2 * (xy + wz),
            1 - 2 * (xx + zz),
            2 * (yz - wx),
            2 * (xz - wy),
            2 * (yz + wx),
            1 - 2 * (xx + yy),
        ],
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def body_x_axis(q: np.ndarray) -> np.ndarray:
    """The body x axis (heading direction) in the world frame of quaternions (..., 4): (..., 3).

    The first column of :func:`quat_to_matrix`, without building the whole matrix.
    """
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=-1)


def yaw_from_quat(q: np.ndarray) -> np.ndarray:
    """Heading (rad, in (-pi, pi]) of quaternions (..., 4) x y z w: the z-rotation of the body x axis."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def world_to_body(vectors: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotate world-frame vectors (..., 3) by the inverse of orientation(s) q (..., 4): (..., 3)."""
    r = quat_to_matrix(q)
    return np.einsum("...ji,...j->...i", r, vectors)


def body_to_world(vectors: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotate body-frame vectors (..., 3) by orientation(s) q (..., 4) into the world frame: (..., 3)."""
    r = quat_to_matrix(q)
    return np.einsum("...ij,...j->...i", r, vectors)


def to_robot_frame(dx: np.ndarray, dy: np.ndarray, yaw: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Plane vectors (dx, dy) rotated by -yaw into the robot frame: (ahead, left), broadcast shape.

    ``ahead = cos(yaw) dx + sin(yaw) dy``, ``left = cos(yaw) dy - sin(yaw) dx``, evaluated in that
    order, so every caller gets the same bits. For a point, pass its offset from the robot.
    """
    return to_robot_frame_cs(dx, dy, np.cos(yaw), np.sin(yaw))


def to_robot_frame_cs(
    dx: np.ndarray, dy: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`to_robot_frame` with ``cos(yaw)`` and ``sin(yaw)`` given, to rotate several vectors by one yaw."""
    return cos_yaw * dx + sin_yaw * dy, cos_yaw * dy - sin_yaw * dx
