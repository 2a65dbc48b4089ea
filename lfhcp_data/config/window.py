"""Parameters of the ``window`` stage (docs/method.md section 2)."""

from __future__ import annotations

from pydantic import Field

from lfhcp_data.config.base import StrictModel


class WindowConfig(StrictModel):
    """How plans are cut from the odometry: one window per ``stride`` steps of 50 Hz odometry."""

    stride: int = Field(
        4,
        ge=1,
        le=10_000,
        description="Odometry steps between window base poses (steps; the paper states none; the public code evaluates every 4th window, LfH/eval.py:334).",
    )
    chunk_windows: int = Field(
        1024, ge=1, le=1_000_000, description="Windows per Zarr chunk along the window axis (windows)."
    )
    zstd_level: int = Field(
        1, ge=0, le=22, description="Zstandard level of the window arrays (0 = no compression)."
    )
