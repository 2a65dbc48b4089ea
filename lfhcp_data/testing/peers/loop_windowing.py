"""The public code's windowing: one window at a time with scipy's Rotation (its Dataset.__getitem__)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from lfhcp_data.kernels.bspline import reference_offsets


def window_one(pos: np.ndarray, ori: np.ndarray, vel: np.ndarray, base: int) -> dict[str, np.ndarray]:
    """The window with base step ``base``: encoder (249, 4), plan_pos/plan_vel (233, 2), reference_pts (34, 2).

    pos (T, 3), ori (T, 4) x y z w, vel (T, 3) world frame.
    """
    offsets = reference_offsets()
    lo, hi = base + offsets[0], base + offsets[-1] + 1
    inv = Rotation.from_quat(ori[base]).inv()
    p = inv.apply(pos[lo:hi] - pos[base])[:, :2]
    v = inv.apply(vel[lo:hi])[:, :2]
    start = -offsets[0]
    return {
        "encoder": np.concatenate([p, v], axis=1),
        "plan_pos": p[start : start + 233],
        "plan_vel": v[start : start + 233],
        "reference_pts": p[offsets - offsets[0]],
    }
