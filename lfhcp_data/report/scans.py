"""Example LiDAR scans as polar plots, forward up, with the obstacles that made them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
from matplotlib.projections.polar import PolarAxes

from lfhcp_data.kernels.raycast import beam_angles
from lfhcp_data.report.png import OBSTACLE_COLOUR, RANDOM_COLOUR, new_figure, png_bytes


def scans_png(
    ranges_m: np.ndarray,
    fov_deg: float,
    max_range_m: float,
    critical: Sequence[np.ndarray],
    random: Sequence[np.ndarray],
    titles: Sequence[str],
    dpi: int,
) -> bytes:
    """One polar panel per scan: ranges_m (n, B) metres over B beams from -fov/2 to +fov/2 degrees.

    critical[i] and random[i] (k, 2): obstacle centres of scan i in the robot frame (x ahead,
    y left, m), drawn as markers; beams with no return (max range) are drawn faint.
    """
    n, beams = ranges_m.shape
    cols = min(n, 4)
    rows = -(-n // cols)
    fig = new_figure(3.0 * cols, 3.2 * rows)
    angles = beam_angles(beams, fov_deg)
    for i in range(n):
        ax = cast(PolarAxes, fig.add_subplot(rows, cols, i + 1, projection="polar"))
        ax.set_theta_zero_location("N")  # forward up, counter-clockwise: left is to the left
        hit = ranges_m[i] < max_range_m
        ax.scatter(angles[~hit], ranges_m[i, ~hit], s=0.5, color="0.85")
        ax.scatter(angles[hit], ranges_m[i, hit], s=1.5, color="tab:blue")
        for centres, colour, marker in ((random[i], RANDOM_COLOUR, "o"), (critical[i], OBSTACLE_COLOUR, "x")):
            if len(centres):
                ax.scatter(
                    np.arctan2(centres[:, 1], centres[:, 0]),
                    np.hypot(centres[:, 0], centres[:, 1]),
                    color=colour,
                    marker=marker,
                    s=20,
                )
        ax.set_rmax(max_range_m)
        ax.set_thetamin(-180)
        ax.set_thetamax(180)
        ax.tick_params(labelsize="x-small")
        ax.set_title(titles[i], fontsize="small")
    return png_bytes(fig, dpi)
