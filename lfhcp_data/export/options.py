"""Options of the two export formats: file sizes and whether obstacle tracks go along.

The defaults are the target ecosystems' own numbers: LeRobot's file limits
(huggingface/lerobot ``src/lerobot/datasets/utils.py`` lines 89-90) and the Hugging Face Hub
viewer's row-group limit (it reads row groups of up to about 286 MiB; 100-300 MB is the advice).
"""

from __future__ import annotations

from pydantic import Field

from lfhcp_data.config.base import StrictModel

MIB = 1 << 20


class LeRobotOptions(StrictModel):
    """How a LeRobot v3.0 export is cut into files."""

    data_files_size_in_mb: int = Field(
        100,
        ge=1,
        le=10_000,
        description="Largest data file, MiB of uncompressed frames (files on disk are smaller); LeRobot's "
        "DEFAULT_DATA_FILE_SIZE_IN_MB, huggingface/lerobot src/lerobot/datasets/utils.py line 90.",
    )
    chunks_size: int = Field(
        1000,
        ge=1,
        le=1_000_000,
        description="Files per chunk folder (chunk-XXX); LeRobot's DEFAULT_CHUNK_SIZE, huggingface/lerobot "
        "src/lerobot/datasets/utils.py line 89.",
    )
    obstacles: bool = Field(
        True,
        description="Add the obstacle tracks as features observation.obstacles.{position,velocity,kind,radius} "
        "(window frame, m and m/s; empty slots are 0 with kind 0, since LeRobot's statistics and lerobot-doctor refuse NaN).",
    )


class HfOptions(StrictModel):
    """How a Hugging Face Parquet export is cut into row groups and files."""

    row_group_mb: int = Field(
        128,
        ge=1,
        le=286,
        description="Row group size, MiB of Arrow data (the rows a reader materialises at once); the Hub's "
        "dataset viewer fails on row groups above about 286 MiB and advises 100-300 MB.",
    )
    row_groups_per_file: int = Field(
        4,
        ge=1,
        le=1000,
        description="Row groups per Parquet file (data/<split>-NNNNN-of-NNNNN.parquet); 4 x 128 MiB keeps files "
        "near 100-200 MB on disk after zstd.",
    )
    obstacles: bool = Field(
        True,
        description="Add the obstacle columns obstacles, obstacle_velocity (NaN in empty slots, as in dataset.zarr), "
        "obstacle_kind and obstacle_radius.",
    )
