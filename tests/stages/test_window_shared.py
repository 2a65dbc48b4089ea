"""Ingest and stride-1 windowing of the real recording (skips with a message where ../shared is absent)."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
import zarr
from rich.console import Console

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.sources.pickle import load_restricted
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store.run import RunDir
from lfhcp_data.testing.peers.loop_windowing import window_one

pytestmark = pytest.mark.integration  # the shared recording's 25,001 windows


def test_shared_recording_gives_25001_windows_matching_the_public_code(shared_recording, tmp_path):
    config = load_pipeline("paper", ["window.stride=1"]).config
    run = RunDir(tmp_path)
    options = RunOptions(sources=(str(shared_recording),), console=Console(quiet=True))
    manifests = run_stages(run, config, options, ["ingest", "window"])
    assert manifests[0].rows == {"odometry": 25249}
    assert (
        manifests[0].extra["sources"][0]["sha256"]
        == "b11b595a515e0227ae1f4fed379847da1db758ccfcf86f8fd0b8b5f504000312"
    )
    assert manifests[1].rows == {"windows": 25001}

    index = pq.read_table(tmp_path / "window" / "index.parquet")
    assert index.column("base_step").to_pylist()[:3] == [8, 9, 10]
    assert index.column("base_step").to_pylist()[-1] == 25249 - 241
    group = zarr.open_group(str(tmp_path / "window" / "windows.zarr"), mode="r")
    assert group["encoder"].shape == (25001, 249, 4) and group["reference_pts"].shape == (25001, 34, 2)
    assert group["basis/position"].shape == (233, 34)

    raw = load_restricted(shared_recording)
    pos, ori, vel = (np.asarray(raw[k], np.float64) for k in ("pos", "ori", "vel"))
    for w in (0, 1234, 25000):
        ref = window_one(pos, ori, vel, w + 8)
        for name in ("encoder", "plan_pos", "plan_vel", "reference_pts"):
            np.testing.assert_allclose(group[name][w], ref[name], atol=2e-5, err_msg=name)
        np.testing.assert_allclose(group["cmd"][w][:, 0], raw["cmd_vel"][w + 8 : w + 8 + 233], atol=1e-6)
    speeds = index.column("mean_speed").to_numpy()
    assert 0.5 < np.median(speeds) < 1.2  # a robot at about 0.8 m/s
