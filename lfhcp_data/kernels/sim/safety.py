"""The public code's deployment safety check: roll a command out and test its box against the scan.

``LfD_2D/run_policy.py`` (``Predictor.bch_safety_check``, lines 196-249) rolls (v, omega) out from
the robot's current pose for 20 Euler steps of 0.01 s (lines 34-35, 214-220: 0.2 s; x and y use
the heading before each step's turn), places 10 points on each side of a 0.42 x 0.33 m box there
(lines 73-91), finds the beam of each point by ``floor((atan2(y, x) + 135 deg) / da)``
(line 238; points outside the 720 beams are not checked) and calls the command unsafe when any
point lies farther than the range its beam reads (``range < distance``, line 247, tolerance 0).
Its point distance is ``np.sqrt(np.square(boundary)).sum(2)``, which is |x| + |y| (line 241),
not the Euclidean distance; ``metric="l1"`` reproduces that, ``"euclidean"`` (the default) is the
distance the check means. The public code extrapolates the scan by the change between its last
two messages times 20 x 0.02 (lines 210-222), 0.4 of one inter-scan change, which this check
leaves out: it tests the current scan, as the issue states.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from lfhcp_data.kernels.raycast import FOV_DEG

SAFETY_BOX_LENGTH = 0.42
SAFETY_BOX_WIDTH = 0.33
ROLLOUT_STEPS = 20
ROLLOUT_DT = 0.01
POINTS_PER_SIDE = 10


def box_boundary(
    length: float = SAFETY_BOX_LENGTH, width: float = SAFETY_BOX_WIDTH, per_side: int = POINTS_PER_SIDE
) -> np.ndarray:
    """Points (4 per_side, 2) m on the box's sides in the robot frame: top, bottom, left, right,
    each ``per_side`` evenly spaced corner to corner (``run_policy.py`` lines 79-91)."""
    hl, hw = length / 2, width / 2
    xx, yy = np.linspace(-hl, hl, per_side), np.linspace(-hw, hw, per_side)
    return np.concatenate(
        [
            np.column_stack([xx, np.full(per_side, hw)]),
            np.column_stack([xx, np.full(per_side, -hw)]),
            np.column_stack([np.full(per_side, -hl), yy]),
            np.column_stack([np.full(per_side, hl), yy]),
        ]
    )


def rollout_pose(command: np.ndarray, steps: int = ROLLOUT_STEPS, dt: float = ROLLOUT_DT) -> np.ndarray:
    """Robot-frame poses (..., 3) reached from the origin under commands (..., 2) by the public
    code's Euler rollout: ``steps`` steps of ``dt`` s, position first with the old heading."""
    command = np.asarray(command, dtype=np.float64)
    v, w = command[..., 0], command[..., 1]
    x = np.zeros_like(v)
    y = np.zeros_like(v)
    yaw = np.zeros_like(v)
    for _ in range(steps):
        x = x + v * np.cos(yaw) * dt
        y = y + v * np.sin(yaw) * dt
        yaw = yaw + w * dt
    return np.stack([x, y, yaw], axis=-1)


def command_unsafe(
    scans: np.ndarray,
    command: np.ndarray,
    *,
    boundary: np.ndarray | None = None,
    metric: Literal["euclidean", "l1"] = "euclidean",
    fov_deg: float = FOV_DEG,
) -> np.ndarray:
    """Whether each command (B, 2) (v, omega) fails the check against its scan (B, n_beams) m: (B,) bool.

    boundary: the box's points (P, 2) in the robot frame (default :func:`box_boundary`).
    """
    scans = np.asarray(scans, dtype=np.float64)
    n_beams = scans.shape[-1]
    points = box_boundary() if boundary is None else np.asarray(boundary, dtype=np.float64)
    pose = rollout_pose(command)
    c, s = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    px = pose[:, 0:1] + c * points[:, 0] - s * points[:, 1]  # (B, P)
    py = pose[:, 1:2] + s * points[:, 0] + c * points[:, 1]
    a_min = -np.deg2rad(fov_deg) / 2
    da = np.deg2rad(fov_deg) / (n_beams - 1)
    beam = np.floor((np.arctan2(py, px) - a_min) / da)
    valid = (beam >= 0) & (beam < n_beams)
    beam = np.where(valid, beam, 0).astype(np.int64)
    distance = np.abs(px) + np.abs(py) if metric == "l1" else np.hypot(px, py)
    reads = np.take_along_axis(scans, beam, axis=1)
    return ((reads < distance) & valid).any(axis=1)
