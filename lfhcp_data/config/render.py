"""Parameters of the ``render`` stage: the dataset's Zarr layout.

The LiDAR itself is fixed by dataset format v1 (docs/method.md sections 7 and 9): 47 scans at 10 Hz,
720 beams over 270 degrees, 5 m range, so it is not configurable here.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from lfhcp_data.config.base import StrictModel


class RenderConfig(StrictModel):
    """How rendered sequences are laid out in ``dataset.zarr``."""

    obstacle_slots: int = Field(
        27, ge=1, le=1000, description="K: obstacle slots per sequence (7 critical + 20 random in the paper)."
    )
    rows_per_chunk: int = Field(
        32, ge=1, le=100_000, description="Sequences per Zarr chunk (~2 MB of scans at 32)."
    )
    rows_per_shard: int = Field(
        2048,
        ge=1,
        le=1_000_000,
        description="Sequences per shard file, the unit of parallel work and of resume (~140 MB of scans at 2048); a multiple of rows_per_chunk.",
    )

    @model_validator(mode="after")
    def _shards_hold_whole_chunks(self) -> RenderConfig:
        if self.rows_per_shard % self.rows_per_chunk:
            raise ValueError(
                f"rows_per_shard ({self.rows_per_shard}) must be a multiple of rows_per_chunk ({self.rows_per_chunk})"
            )
        return self
