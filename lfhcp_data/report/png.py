"""Figures to PNG bytes with matplotlib's Agg canvas: no display, no pyplot state, no files.

Every figure function of this package builds a ``Figure`` with :func:`new_figure` and returns
:func:`png_bytes` of it; the report embeds those bytes. Saving drops the "Software" metadata, so the
same data give the same bytes on every run.
"""

from __future__ import annotations

import io

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

PLAN_COLOUR = "tab:green"  # the robot's plan, as in the paper's figures
OBSTACLE_COLOUR = "tab:red"  # critical obstacles
RANDOM_COLOUR = "0.55"  # random (augmentation) obstacles


def new_figure(width_in: float, height_in: float) -> Figure:
    """A blank figure of the given size (inches) attached to an Agg canvas."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def png_bytes(fig: Figure, dpi: int) -> bytes:
    """The figure rendered as PNG at ``dpi``, without metadata that would change between runs."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return buffer.getvalue()
