"""Coverage figures: DCS against samples per window (the paper's "DCS increases with more samples"),
and the 15 component subsets beside the paper's Table II."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from lfhcp_data.report.png import new_figure, png_bytes

SAMPLES_AXIS = "samples per window S (sample ids below S)"
SEQUENCES_AXIS = "sequences (those of sample id below S)"


def dcs_curve_png(
    curves: Mapping[str, Sequence[tuple[int, float]]], dpi: int, x_label: str = SAMPLES_AXIS
) -> bytes:
    """DCS (%) over all four components against S (or, with ``x_label`` SEQUENCES_AXIS, against the
    sequences scored), one line per named curve of (x, DCS) points.

    A curve named with "paper" is drawn dashed (the authors' figure), one named with "pool" dotted
    (the sample stage's pool, before render).
    """
    fig = new_figure(6.0, 3.6)
    ax = fig.add_subplot()
    for name, points in curves.items():
        if not points:
            continue
        s, dcs = np.array([p[0] for p in points]), np.array([p[1] for p in points])
        ax.plot(s, dcs, "--" if "paper" in name else ":" if "pool" in name else "-", marker="o", label=name)
    ax.set_xscale("log")
    ax.set_xlabel(x_label)
    ax.set_ylabel("DCS, r, theta, s, psi (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return png_bytes(fig, dpi)


def dcs_subsets_png(labels: Sequence[str], columns: Mapping[str, Sequence[float | None]], dpi: int) -> bytes:
    """Grouped horizontal bars: DCS (%) of each subset (labels, Table II order) per named column."""
    fig = new_figure(6.4, 0.32 * len(labels) + 1.5)
    ax = fig.add_subplot()
    y = np.arange(len(labels))
    height = 0.8 / max(len(columns), 1)
    for i, (name, values) in enumerate(columns.items()):
        v = np.array([np.nan if x is None else x for x in values], dtype=np.float64)
        ax.barh(y + (i - (len(columns) - 1) / 2) * height, v, height=height, label=name)
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("DCS (%)")
    ax.grid(True, axis="x", alpha=0.3)
    fig.legend(loc="outside lower center", ncols=len(columns), fontsize="small")
    return png_bytes(fig, dpi)
