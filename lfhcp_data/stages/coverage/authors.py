"""The authors'-frame diagnostic: which sequences it scores, and the yaw their bearings are turned by.

The public DCS function (``debugging_utils.obstacle_distribution_metric``) is not published. Its
inputs, as the public renderer stores them, carry the robot's world yaw: ``sd_psi`` is saved before
the window's base yaw is removed (``LfD_2D/render_demo_2D_mpi.py:317-321``), while the obstacle
positions are in the window frame; so its bearings and headings are the robot-frame ones turned by
each window's world base yaw. The render it scored used every 4th accepted window
(``render_demo_2D_mpi.py:32``, ``downsample = 4``, applied at :899 to the filter's output in window
order) and the paper's S2 = 50 samples. This module rebuilds that recipe from a run's window and
filter stages; a published dataset holds no world yaw, so there it cannot be computed.

Table II's two columns were scored with different settings, so the diagnostic has one recipe per
column (:data:`COLUMNS`, picked by ``coverage.authors_column``). LfH-CP's is the render's above.
Dyna-LfLH's is the notebook's (``visualization/coverage_metric.ipynb`` cell 3): the evaluated
draws of ``LfH_eval.p`` themselves, one per window (every evaluated window, no downsample), their
tracks every 5th plan step (the render's 47 steps), speed bounds [0, 1] m/s and centre distance
[0.65, 2.5] m (Table I's r for the 0.5 m radius), 5-degree bins, turned by the recorded world
orientation as LfH-CP's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfhcp_data.config.coverage import DYNA_LFLH_COLUMN, LFH_CP_COLUMN
from lfhcp_data.kernels.frames import yaw_from_quat
from lfhcp_data.layout import FILTER_DRAWS, WINDOW_ARRAYS
from lfhcp_data.store.arrays import open_group, read
from lfhcp_data.store.location import StorePath
from lfhcp_data.store.tables import read_parquet

UNAVAILABLE = "needs the run's window and filter stages (each window's world base yaw and the accepted windows); a dataset alone holds neither"
DYNA_LFLH_NOTE = "the paper's Dyna-LfLH column was computed with speed bounds [0, 1] m/s (visualization/coverage_metric.ipynb), not Table I's [1, 2]"


@dataclass(frozen=True)
class Column:
    """How the diagnostic is scored as one of Table II's columns.

    paper: index of the column in ``PAPER_TABLE_II``'s pairs (0 LfH-CP, 1 Dyna-LfLH); window_every:
    every how many accepted windows are scored; samples: sample ids below it are scored; speed: the
    (low, high) m/s of s on the authors' grid, None for the configured bounds (the resolution is
    always the configured one); label: what the diagnostic is, in the document.
    """

    name: str
    paper: int
    window_every: int
    samples: int
    speed: tuple[float, float] | None
    label: str
    paper_note: str


COLUMNS: dict[str, Column] = {
    LFH_CP_COLUMN: Column(
        LFH_CP_COLUMN,
        paper=0,
        window_every=4,  # every 4th accepted window (render_demo_2D_mpi.py:32, 899)
        samples=50,  # sample ids below the paper's S2
        speed=None,
        label=(
            "diagnostic, not a robot-frame DCS: theta and psi turned by each window's world base yaw, as the public code's coverage "
            "inputs were (sd_psi saved before the base yaw is removed, LfD_2D/render_demo_2D_mpi.py:317-321); every 4th accepted window "
            "(render_demo_2D_mpi.py:32, 899); sample ids below 50; the authors' 19 x 73 x 11 x 73 grid"
        ),
        paper_note=DYNA_LFLH_NOTE,
    ),
    DYNA_LFLH_COLUMN: Column(
        DYNA_LFLH_COLUMN,
        paper=1,
        window_every=1,  # every evaluated window: LfH_eval.p's 4,734 (coverage_metric.ipynb cells 2-3)
        samples=1,  # one draw per window, the eval's
        speed=(0.0, 1.0),  # SPEED_BOUNDS=[0, 1] (coverage_metric.ipynb cell 3)
        label=(
            "diagnostic, not a robot-frame DCS: the paper's Dyna-LfLH column as visualization/coverage_metric.ipynb cell 3 "
            "scored it: theta and psi turned by each window's world base yaw (the recorded world orientation, raw_ori); every "
            "accepted window; sample ids below 1 (one draw per window); tracks every 5th plan step (the render's 47); speed "
            "bounds [0, 1] m/s; the authors' grid on Table I's r, theta and psi"
        ),
        paper_note="the paper's Dyna-LfLH column, computed with these speed bounds, [0, 1] m/s; the LfH-CP column used Table I's [1, 2] and is not shown",
    ),
}


def window_yaw_deg(
    window_dir: StorePath, filter_dir: StorePath, every: int = COLUMNS[LFH_CP_COLUMN].window_every
) -> np.ndarray:
    """Per window of the run (W,) float64: the world yaw of its base pose (deg), NaN outside the subsample.

    The subsample is every ``every``-th window (a column's ``window_every``), by rank, of the windows
    the filter accepted (any accepted draw), in window_id order, counted before the sampler drops any.
    """
    group = open_group(window_dir / WINDOW_ARRAYS)
    base = read(group, "odom_ori", (slice(None), 0)).astype(np.float64)  # (W, 4) x y z w
    draws = read_parquet(filter_dir / FILTER_DRAWS, ["window_id", "accepted"])
    accepted = np.unique(
        draws.column("window_id").to_numpy()[draws.column("accepted").to_numpy(zero_copy_only=False)]
    )
    yaw = np.full(len(base), np.nan)
    kept = accepted[::every]
    yaw[kept] = np.degrees(yaw_from_quat(base[kept]))
    return yaw
