"""Parameters of the ``report`` stage: what the self-contained ``report.html`` shows."""

from __future__ import annotations

from pydantic import Field

from lfhcp_data.config.base import StrictModel


class ReportConfig(StrictModel):
    """Which window, scans and reconstructions the report's figures draw, and how large."""

    title: str = Field(
        "LfH-CP dataset report", min_length=1, max_length=200, description="Heading of the report."
    )
    trajectory_window: int | None = Field(
        None,
        ge=0,
        description="Window whose generated obstacle trajectories are drawn (paper Fig. 3); None = the accepted window with the most critical points.",
    )
    max_trajectories: int = Field(
        300,
        ge=1,
        le=100_000,
        description="Most generated obstacle trajectories drawn for that window (trajectories).",
    )
    reconstruction_panels: int = Field(
        4, ge=1, le=32, description="Windows shown in the phase-1 vs phase-2 reconstruction figure (windows)."
    )
    example_scans: int = Field(
        4, ge=1, le=32, description="Example LiDAR scans drawn as polar plots (scans)."
    )
    scan_step: int = Field(
        23,
        ge=0,
        le=46,
        description="Which of a sequence's 47 scans the examples show (0 = plan start, 46 = 4.6 s).",
    )
    max_points: int = Field(
        200_000,
        ge=1_000,
        le=10_000_000,
        description="Most critical points drawn in the critical-point map; more are thinned evenly (points).",
    )
    dpi: int = Field(
        110, ge=50, le=300, description="Resolution of the embedded PNG figures (dots per inch)."
    )
