"""What each stage kept and why it dropped the rest: one bar panel per stage."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lfhcp_data.report.png import new_figure, png_bytes

KEPT_COLOUR, DROPPED_COLOUR = "tab:green", "tab:red"


def outcomes_png(stages: Mapping[str, Mapping[str, int]], kept: Mapping[str, str], dpi: int) -> bytes:
    """stages: stage -> {outcome: count}; kept: stage -> the outcome that means "kept" (green).

    Every other outcome is a drop reason (red), drawn with its share of the stage's total.
    """
    n = max(len(stages), 1)
    heights = [max(len(c), 1) for c in stages.values()] or [1]
    fig = new_figure(6.4, 0.35 * sum(heights) + 0.8 * n)
    axes = fig.subplots(n, 1, squeeze=False, height_ratios=heights)[:, 0]
    for ax, (stage, counts) in zip(axes, stages.items()):
        labels = list(counts)
        values = np.array([counts[k] for k in labels], dtype=np.float64)
        total = values.sum()
        colours = [KEPT_COLOUR if k == kept.get(stage) else DROPPED_COLOUR for k in labels]
        y = np.arange(len(labels))
        ax.barh(y, values, color=colours)
        for yi, v in zip(y, values):
            ax.text(
                v,
                yi,
                f" {v:,.0f} ({100 * v / total:.1f} %)" if total else " 0",
                va="center",
                fontsize="x-small",
            )
        ax.set_yticks(y, labels, fontsize="small")
        ax.invert_yaxis()
        ax.set_xlim(0, max(values.max(initial=0) * 1.35, 1))
        ax.set_title(stage, fontsize="small", loc="left")
        ax.grid(True, axis="x", alpha=0.3)
    return png_bytes(fig, dpi)
