"""Phase-1 vs phase-2 reconstructions (the paper's "Reconstructed trajectories from Phase 1 (P1) and
Phase 2 (P2) using obstacles at their critical points"): one panel per window."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.patches import Circle

from lfhcp_data.report.png import OBSTACLE_COLOUR, PLAN_COLOUR, new_figure, png_bytes

P1_COLOUR, P2_COLOUR = "tab:blue", "tab:orange"


def reconstructions_png(
    window_ids: Sequence[int],
    plans: np.ndarray,
    phase1: np.ndarray,
    phase2: np.ndarray,
    loss1: np.ndarray,
    loss2: np.ndarray,
    centres1: np.ndarray,
    centres2: np.ndarray,
    radius: float,
    dpi: int,
) -> bytes:
    """Per window: the plan and its decoded reconstructions after phase 1 and after phase 2.

    plans, phase1, phase2 (W, 233, 2) m, window frame; loss1, loss2 (W,) reconstruction losses;
    centres1, centres2 (W, N, 2) m: the obstacles of each phase (phase 2's at their critical
    points; NaN where absent); radius: obstacle radius (m).
    """
    n = len(window_ids)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig = new_figure(3.2 * cols, 3.2 * rows)
    for i in range(n):
        ax = fig.add_subplot(rows, cols, i + 1)
        for centre in centres1[i][np.isfinite(centres1[i]).all(axis=1)]:
            ax.add_patch(
                Circle(tuple(centre), radius, fill=False, edgecolor=P1_COLOUR, alpha=0.5, linewidth=0.8)
            )
        for centre in centres2[i][np.isfinite(centres2[i]).all(axis=1)]:
            ax.add_patch(Circle(tuple(centre), radius, color=OBSTACLE_COLOUR, alpha=0.25))
        ax.plot(plans[i, :, 0], plans[i, :, 1], color=PLAN_COLOUR, linewidth=3, alpha=0.6, label="plan p")
        ax.plot(
            phase1[i, :, 0], phase1[i, :, 1], color=P1_COLOUR, linewidth=1.2, label=f"P1 loss {loss1[i]:.3g}"
        )
        ax.plot(
            phase2[i, :, 0],
            phase2[i, :, 1],
            "--",
            color=P2_COLOUR,
            linewidth=1.2,
            label=f"P2 loss {loss2[i]:.3g}",
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"window {window_ids[i]}", fontsize="small")
        ax.tick_params(labelsize="x-small")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    return png_bytes(fig, dpi)
