"""The simulator's LiDAR: the dataset's sensor exactly, plus axis-aligned walls.

Circles go through :func:`lfhcp_data.kernels.raycast.render_scans_mm`, the kernel the ``render``
stage uses, so a scene of circles alone gives its bytes exactly: 720 beams from -135 to +135
degrees, 5 m, uint16 millimetres. Walls (boxes the renderer cannot draw) get an exact ray-box
intersection (the slab method) here, rounded to float32 and quantised exactly as the renderer
quantises; quantisation is monotone, so the beam-wise minimum of the two quantised scans is the
quantised scan of the whole scene. A sensor inside a wall reads 0 on every beam, the renderer's
convention for a sensor inside an obstacle. :func:`scan_metres` turns millimetres into the
float32 metres the loader serves (``lfhcp_data/loader.py``: ``scans /= np.float32(1000)``).
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.raycast import FOV_DEG, MAX_RANGE, N_BEAMS, beam_angles, quantise_mm, render_scans_mm

MM_PER_M = np.float32(1000.0)


def scan_metres(scans_mm: np.ndarray) -> np.ndarray:
    """Scans (..., n_beams) uint16 mm as float32 metres, bit for bit what the dataset loader gives."""
    return np.asarray(scans_mm).astype(np.float32) / MM_PER_M


def render_scene_mm(
    poses: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    walls: np.ndarray | None = None,
    *,
    n_beams: int = N_BEAMS,
    fov_deg: float = FOV_DEG,
    max_range: float = MAX_RANGE,
) -> np.ndarray:
    """Scans (S, n_beams) uint16 mm of circles and walls seen from sensor poses (S, 3) x, y, yaw.

    centres (S, K, 2) m (NaN rows are empty slots) and radii (K,) or (S, K) m as for
    ``render_scans_mm``; walls (W, 4) or (S, W, 4) rows x_min, y_min, x_max, y_max (m), NaN rows
    empty. Without walls the result is ``render_scans_mm``'s, byte for byte.
    """
    scans = render_scans_mm(poses, centres, radii, n_beams=n_beams, fov_deg=fov_deg, max_range=max_range)
    if walls is None or np.size(walls) == 0:
        return scans
    ranges = wall_ranges(poses, walls, n_beams=n_beams, fov_deg=fov_deg, max_range=max_range)
    return np.minimum(scans, quantise_mm(ranges.astype(np.float32), max_range))


def wall_ranges(
    poses: np.ndarray,
    walls: np.ndarray,
    *,
    n_beams: int = N_BEAMS,
    fov_deg: float = FOV_DEG,
    max_range: float = MAX_RANGE,
) -> np.ndarray:
    """Ranges (S, n_beams) float64 m from sensor poses (S, 3) to walls (W, 4) or (S, W, 4); ``max_range``
    where a beam meets no wall within it, 0 on every beam of a sensor inside (or on) a wall.

    Slab method: a beam o + t u is inside the box for t between the largest entry and the smallest
    exit of its x and y slabs. A beam parallel to a slab and exactly on its boundary grazes the box
    and counts as a hit (contact).
    """
    poses = np.asarray(poses, dtype=np.float64)
    walls = np.broadcast_to(np.asarray(walls, dtype=np.float64), (len(poses), *np.shape(walls)[-2:]))
    outside = np.maximum(
        np.maximum(walls[..., :2] - poses[:, None, :2], poses[:, None, :2] - walls[..., 2:]), 0.0
    )
    if not (np.hypot(outside[..., 0], outside[..., 1]) < max_range).any():  # NaN (empty) compares False
        return np.full((len(poses), n_beams), float(max_range))
    angles = poses[:, 2:3] + beam_angles(n_beams, fov_deg)  # (S, n_beams)
    direction = np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, :, None, :]  # (S, n, 1, 2)
    origin = poses[:, None, None, :2]
    lo, hi = walls[:, None, :, :2], walls[:, None, :, 2:]  # (S, 1, W, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (lo - origin) / direction
        t_hi = (hi - origin) / direction
    near, far = np.minimum(t_lo, t_hi), np.maximum(t_lo, t_hi)
    # A beam parallel to a slab is inside it for all t or for none (0 / 0 on its boundary is NaN).
    parallel = direction == 0
    within = (lo <= origin) & (origin <= hi)
    near = np.where(parallel, np.where(within, -np.inf, np.inf), near)
    far = np.where(parallel, np.where(within, np.inf, -np.inf), far)
    enter, leave = near.max(axis=-1), far.min(axis=-1)  # (S, n, W)
    empty = np.isnan(walls).any(axis=-1)[:, None, :]
    hit = (enter <= leave) & (leave >= 0) & ~empty
    t = np.where(hit, np.maximum(enter, 0.0), np.inf)
    ranges = np.minimum(t.min(axis=-1), max_range)
    inside = (
        ((poses[:, None, :2] >= walls[..., :2]) & (poses[:, None, :2] <= walls[..., 2:]))
        .all(axis=-1)
        .any(axis=-1)
    )
    ranges[inside] = 0.0
    return ranges
