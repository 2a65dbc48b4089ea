"""Small sets of real-looking windows: the synthetic robot cut by the windowing kernel."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfhcp_data.config.ingest import SyntheticConfig
from lfhcp_data.kernels.windowing import cut_windows, window_bases
from lfhcp_data.models.plans import Plans
from lfhcp_data.sources.synthetic import simulate


def synthetic_plans(duration_s: float = 40.0, stride: int = 8, seed: int = 0) -> Plans:
    """Windows of ``duration_s`` of the synthetic robot every ``stride`` steps, as ``Plans``."""
    rec = simulate(SyntheticConfig(duration_s=duration_s, seed=seed), 50.0)
    cmd = np.stack([rec["cmd_v"], rec["cmd_w"]], axis=1)
    windows = cut_windows(rec["pos"], rec["ori"], rec["vel"], cmd, window_bases(len(rec["pos"]), stride))
    return Plans.from_arrays(windows.__dict__)


@pytest.fixture(scope="session")
def plans() -> Plans:
    """About 220 windows (40 s at stride 8)."""
    return synthetic_plans()


@pytest.fixture(autouse=True)
def one_thread():
    """These tensors are small: one torch thread is faster, and immune to other processes on a
    shared machine (OpenMP threads that spin-wait for each other slow down many times there)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
