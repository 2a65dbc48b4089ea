"""The public code's LiDAR renderer as a peer: a Python loop over beams, and in it over obstacles.

The authors' renderer (``render_laser_scan`` calling ``find_raycast`` in the public LfH-CP code)
transforms the obstacles into the robot frame once per scan, then for every beam and every
obstacle in turn computes the beam direction's cos and sin and solves the quadratic
``A l^2 + B l + C = 0`` of the ray meeting an axis-aligned ellipse, all with numpy scalars. This
module keeps that structure, written afresh, so that it costs what the public code costs (about
22 scans/s per core with 27 obstacles, ``benchmarks/render.py`` in docs/benchmarks.md) and shares no code
with ``lfhcp_data.kernels.raycast``: it is the benchmark's baseline and the kernel's independent
oracle in the tests. It follows this
project's conventions where the public code differs: ellipses may be rotated, NaN centre rows are
empty slots, and a sensor on or inside an obstacle reads 0 (the public code returned the distance
to where the beam leaves the obstacle).
"""

from __future__ import annotations

import numpy as np


def render_scans_loop(
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray | None = None,
    *,
    n_beams: int = 720,
    fov_deg: float = 270.0,
    max_range: float = 5.0,
    semi_axes: np.ndarray | None = None,
    ellipse_yaw: np.ndarray | None = None,
) -> np.ndarray:
    """Ranges (S, n_beams) float64, metres, with the arguments of ``raycast.render_scans``.

    poses (S, 3) x, y, yaw; centres (S, K, 2), NaN rows empty; radii (K,) or (S, K), or semi_axes
    (K, 2) or (S, K, 2) with ellipse_yaw (K,) or (S, K) (0 when omitted).
    """
    poses = np.asarray(poses, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3 or centres.shape[:1] + centres.shape[2:] != (len(poses), 2):
        raise ValueError(f"need poses (S, 3) and centres (S, K, 2), got {poses.shape} and {centres.shape}")
    if (radii is None) == (semi_axes is None):
        raise ValueError("give exactly one of radii and semi_axes")
    sk = centres.shape[:2]
    if radii is not None:
        r = np.broadcast_to(np.asarray(radii, dtype=np.float64), sk)
        axes = np.stack([r, r], axis=-1)
    else:
        axes = np.broadcast_to(np.asarray(semi_axes, dtype=np.float64), (*sk, 2))
    yaws = np.broadcast_to(np.asarray(0.0 if ellipse_yaw is None else ellipse_yaw, dtype=np.float64), sk)
    thetas = np.linspace(-np.deg2rad(fov_deg) / 2, np.deg2rad(fov_deg) / 2, n_beams)

    scans = np.empty((len(poses), n_beams))
    for i, (px, py, yaw) in enumerate(poses):
        # Each obstacle as the sensor's position in the ellipse's own axes and the turn from those
        # axes to the sensor's heading.
        obstacles = [
            (
                np.cos(phi) * (px - cx) + np.sin(phi) * (py - cy),
                -np.sin(phi) * (px - cx) + np.cos(phi) * (py - cy),
                yaw - phi,
                a,
                b,
            )
            for (cx, cy), (a, b), phi in zip(centres[i], axes[i], yaws[i])
            if not (np.isnan(cx) or np.isnan(cy))
        ]
        for j, theta in enumerate(thetas):
            scan = max_range
            for x, y, turn, a, b in obstacles:
                hit = _ray_ellipse(x, y, theta + turn, a, b)
                if hit is not None:
                    scan = np.minimum(scan, hit)
            scans[i, j] = scan
    return scans


def _ray_ellipse(x: float, y: float, angle: float, a: float, b: float) -> float | None:
    """Distance along a ray to the ellipse x^2 / a^2 + y^2 / b^2 = 1; None on a miss, 0 from inside.

    The ray starts at (x, y) with direction ``angle``, both in the ellipse's own axes; the
    distance is the smallest root l >= 0 of A l^2 + B l + C = 0.
    """
    c, s = np.cos(angle), np.sin(angle)
    big_a = c**2 / a**2 + s**2 / b**2
    big_b = 2 * c * x / a**2 + 2 * s * y / b**2
    big_c = x**2 / a**2 + y**2 / b**2 - 1
    if big_c <= 0:
        return 0.0
    delta = big_b**2 - 4 * big_a * big_c
    if delta < 0:
        return None
    near = (-big_b - np.sqrt(delta)) / (2 * big_a)
    return near if near >= 0 else None
