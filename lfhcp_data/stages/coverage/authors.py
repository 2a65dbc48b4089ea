"""The authors'-frame diagnostic: which sequences it scores, and the yaw their bearings are turned by.

The public DCS function (``debugging_utils.obstacle_distribution_metric``) is not published. Its
inputs, as the public renderer stores them, carry the robot's world yaw: ``sd_psi`` is saved before
the window's base yaw is removed (``LfD_2D/render_demo_2D_mpi.py:317-321``), while the obstacle
positions are in the window frame; so its bearings and headings are the robot-frame ones turned by
each window's world base yaw. The render it scored used every 4th accepted window
(``render_demo_2D_mpi.py:32``, ``downsample = 4``, applied at :899 to the filter's output in window
order) and the paper's S2 = 50 samples. This module rebuilds that recipe from a run's window and
filter stages; a published dataset holds no world yaw, so there it cannot be computed.
"""

from __future__ import annotations

import numpy as np

from lfhcp_data.kernels.frames import yaw_from_quat
from lfhcp_data.layout import FILTER_DRAWS, WINDOW_ARRAYS
from lfhcp_data.store.arrays import open_group, read
from lfhcp_data.store.location import StorePath
from lfhcp_data.store.tables import read_parquet

WINDOW_EVERY = 4  # every 4th accepted window (render_demo_2D_mpi.py:32, 899)
SAMPLES = 50  # sample ids below the paper's S2
LABEL = (
    "diagnostic, not a robot-frame DCS: theta and psi turned by each window's world base yaw, as the public code's coverage "
    "inputs were (sd_psi saved before the base yaw is removed, LfD_2D/render_demo_2D_mpi.py:317-321); every 4th accepted window "
    "(render_demo_2D_mpi.py:32, 899); sample ids below 50; the authors' 19 x 73 x 11 x 73 grid"
)
UNAVAILABLE = "needs the run's window and filter stages (each window's world base yaw and the accepted windows); a dataset alone holds neither"
DYNA_LFLH_NOTE = "the paper's Dyna-LfLH column was computed with speed bounds [0, 1] m/s (visualization/coverage_metric.ipynb), not Table I's [1, 2]"


def window_yaw_deg(window_dir: StorePath, filter_dir: StorePath) -> np.ndarray:
    """Per window of the run (W,) float64: the world yaw of its base pose (deg), NaN outside the subsample.

    The subsample is every ``WINDOW_EVERY``-th window, by rank, of the windows the filter accepted
    (any accepted draw), in window_id order, counted before the sampler drops any.
    """
    group = open_group(window_dir / WINDOW_ARRAYS)
    base = read(group, "odom_ori", (slice(None), 0)).astype(np.float64)  # (W, 4) x y z w
    draws = read_parquet(filter_dir / FILTER_DRAWS, ["window_id", "accepted"])
    accepted = np.unique(
        draws.column("window_id").to_numpy()[draws.column("accepted").to_numpy(zero_copy_only=False)]
    )
    yaw = np.full(len(base), np.nan)
    kept = accepted[::WINDOW_EVERY]
    yaw[kept] = np.degrees(yaw_from_quat(base[kept]))
    return yaw
