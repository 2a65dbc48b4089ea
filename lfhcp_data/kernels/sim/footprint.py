"""Exact gaps between the robot's box footprint and circles or axis-aligned wall boxes.

The footprint is a rectangle centred on the robot pose (x, y, yaw), ``half_length`` along the
heading and ``half_width`` across it (m). A gap is the Euclidean distance between the two shapes,
0 where they touch or overlap, so contact is ``gap <= 0`` and touching counts. Default size: the
Jackal's outer dimensions, 0.508 x 0.430 m (Clearpath's specification, with the fenders); the
Gazebo model's collision shapes (``jackal/jackal``, ``jackal_description/urdf/jackal.urdf.xacro``:
a 0.42 x 0.31 m chassis and four 0.098 m wheels at +-0.131, +-0.188 m) fit inside 0.458 x 0.416 m.

Walls are rows (x_min, y_min, x_max, y_max) (m); a row of NaN is an empty slot whose gap is
``inf``, as is an empty circle slot (a NaN centre).
"""

from __future__ import annotations

import numpy as np

JACKAL_LENGTH = 0.508
JACKAL_WIDTH = 0.430


def box_corners(pose: np.ndarray, half_length: float, half_width: float) -> np.ndarray:
    """The four corners (..., 4, 2) of footprints at poses (..., 3), counter-clockwise from front-left."""
    pose = np.asarray(pose, dtype=np.float64)
    local = np.array(
        [
            [half_length, half_width],
            [-half_length, half_width],
            [-half_length, -half_width],
            [half_length, -half_width],
        ]
    )
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x = pose[..., 0:1] + c * local[:, 0] - s * local[:, 1]
    y = pose[..., 1:2] + s * local[:, 0] + c * local[:, 1]
    return np.stack([x, y], axis=-1)


def point_box_distance(
    points: np.ndarray, pose: np.ndarray, half_length: float, half_width: float
) -> np.ndarray:
    """Distances (...) from points (..., 2) to footprints at poses (..., 3) broadcast with them; 0 inside."""
    pose = np.asarray(pose, dtype=np.float64)
    dx = points[..., 0] - pose[..., 0]
    dy = points[..., 1] - pose[..., 1]
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    ahead = np.abs(c * dx + s * dy) - half_length
    left = np.abs(c * dy - s * dx) - half_width
    return np.hypot(np.maximum(ahead, 0.0), np.maximum(left, 0.0))


def box_circle_gaps(
    pose: np.ndarray, half_length: float, half_width: float, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Gaps (B, K) between footprints at poses (B, 3) and circles centres (B, K, 2), radii (K,) or (B, K).

    The distance from the centre to the box less the radius, floored at 0; ``inf`` for a NaN centre.
    """
    pose = np.asarray(pose, dtype=np.float64)
    distance = point_box_distance(
        np.asarray(centres, dtype=np.float64), pose[:, None, :], half_length, half_width
    )
    gaps = np.maximum(distance - np.asarray(radii, dtype=np.float64), 0.0)
    return np.where(np.isnan(gaps), np.inf, gaps)


def box_wall_gaps(pose: np.ndarray, half_length: float, half_width: float, walls: np.ndarray) -> np.ndarray:
    """Gaps (B, W) between footprints at poses (B, 3) and axis-aligned boxes walls (B, W, 4) or (W, 4).

    Separating-axis test on the two boxes' four edge normals: overlap (touching included) on every
    axis means contact, gap 0. Otherwise the closest pair of points of two disjoint convex polygons
    has a vertex of one of them, so the gap is the smallest distance from a footprint corner to the
    wall box or from a wall corner to the footprint.
    """
    pose = np.asarray(pose, dtype=np.float64)
    walls = np.broadcast_to(np.asarray(walls, dtype=np.float64), (len(pose), *np.shape(walls)[-2:]))
    lo, hi = walls[..., :2], walls[..., 2:]  # (B, W, 2)
    wall_centre, wall_half = (lo + hi) / 2, (hi - lo) / 2
    c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]  # (B, 1)
    offset = wall_centre - pose[:, None, :2]
    # World axes: the footprint's half extent along x and y against the wall's.
    extent = np.stack(
        [np.abs(c) * half_length + np.abs(s) * half_width, np.abs(s) * half_length + np.abs(c) * half_width],
        axis=-1,
    )
    overlap = (np.abs(offset) <= extent + wall_half).all(axis=-1)  # extent (B, 1, 2)
    # Footprint axes: the wall's half extent projected on the heading and on its normal.
    along = (
        np.abs(c * offset[..., 0] + s * offset[..., 1])
        <= half_length + np.abs(c) * wall_half[..., 0] + np.abs(s) * wall_half[..., 1]
    )
    across = (
        np.abs(c * offset[..., 1] - s * offset[..., 0])
        <= half_width + np.abs(s) * wall_half[..., 0] + np.abs(c) * wall_half[..., 1]
    )
    overlap &= along & across

    corners = box_corners(pose, half_length, half_width)[:, None, :, :]  # (B, 1, 4, 2)
    outside = np.maximum(np.maximum(lo[:, :, None, :] - corners, corners - hi[:, :, None, :]), 0.0)
    to_wall = np.hypot(outside[..., 0], outside[..., 1]).min(axis=-1)  # (B, W)
    wall_corners = np.stack(
        [
            np.stack([lo[..., 0], lo[..., 1]], -1),
            np.stack([hi[..., 0], lo[..., 1]], -1),
            np.stack([hi[..., 0], hi[..., 1]], -1),
            np.stack([lo[..., 0], hi[..., 1]], -1),
        ],
        axis=-2,
    )  # (B, W, 4, 2)
    to_box = point_box_distance(wall_corners, pose[:, None, None, :], half_length, half_width).min(axis=-1)
    gaps = np.where(overlap, 0.0, np.minimum(to_wall, to_box))
    return np.where(np.isnan(walls).any(axis=-1), np.inf, gaps)
