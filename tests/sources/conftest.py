"""Fixtures of the source tests: a default config and one small recording in the pickle format."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.sources import Odometry, read_source
from tests.factories import recording, write_pickle

STEPS = 400  # 8 s at 50 Hz: more than one 249-step window


@pytest.fixture
def config() -> IngestConfig:
    """The default ingest configuration."""
    return IngestConfig()


@pytest.fixture
def rec() -> dict[str, np.ndarray]:
    """A 400-step recording in the pickle format (float32 arrays, 50 Hz)."""
    return recording(STEPS)


@pytest.fixture
def pickled(tmp_path: Path, rec: dict[str, np.ndarray], config: IngestConfig) -> Odometry:
    """The recording read through the pickle reader: what every other format must reproduce."""
    return read_source(write_pickle(tmp_path / "rec.p", rec), config)
