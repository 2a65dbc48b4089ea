"""Stage ``filter`` through a small synthetic run: the two tables agree with each other and the rules."""

from __future__ import annotations

import shutil

import numpy as np
import polars as pl
import pytest
from rich.console import Console

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.kernels.selection import REASONS
from lfhcp_data.stages.base import RunOptions
from lfhcp_data.stages.filter import CRITICAL_POINTS_FILE, WINDOWS_FILE
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store.run import RunDir

TINY = [
    "ingest.synthetic.duration_s=30", "hallucinate.n_obstacles=5", "hallucinate.phase1_epochs=3",
    "hallucinate.phase2_epochs=3", "hallucinate.tau_anneal_epochs=2", "hallucinate.batch_size=32",
    "hallucinate.batches_per_epoch=2", "hallucinate.reconstruction_windows=2",
    "filter.max_loss_ratio=0.9", "filter.batch_windows=64",  # a loose rule, so that a barely trained h passes some
]
ALL = ["ingest", "window", "hallucinate", "filter"]


def run(root, overrides=(), stages=ALL):
    config, _ = load_pipeline("quick", [*TINY, *overrides])
    return run_stages(RunDir(root), config, RunOptions(console=Console(quiet=True)), stages)[-1]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def filtered(tmp_path_factory):
    root = tmp_path_factory.mktemp("filter")
    return root, run(root)


def tables(root):
    return pl.read_parquet(root / "filter" / WINDOWS_FILE), pl.read_parquet(root / "filter" / CRITICAL_POINTS_FILE)


def test_windows_and_critical_points_agree(filtered):
    root, manifest = filtered
    windows, points = tables(root)
    assert windows["window_id"].to_list() == list(range(157)) and set(windows["sample"]) == {0}
    assert set(windows["reason"]) <= set(REASONS)
    assert (windows["accepted"] == (windows["reason"] == "accepted")).all()
    assert windows["accepted"].sum() >= 5, windows["reason"].value_counts()
    assert (windows["n_selected"] <= 5).all() and (windows["tries"] == 1).all()
    assert (windows["final_loss"] <= windows["baseline_loss"] + 1e-12).all()
    kept = windows.filter(pl.col("accepted"))
    assert (kept["final_loss"] <= 0.9 * kept["baseline_loss"]).all()
    assert set(points["window_id"]) == set(kept["window_id"])
    by_window = {row["window_id"]: row for row in kept.iter_rows(named=True)}
    for (window_id,), group in points.group_by("window_id"):
        row = by_window[window_id]
        assert group["rank"].to_list() == list(range(row["n_selected"]))
        assert group["obstacle"].is_unique().all()
        loss = group["loss_after"].to_numpy()
        assert (np.diff(loss) < 0).all() and loss[-1] == pytest.approx(row["final_loss"])
    assert points["t_crit_index"].is_between(0, 33).all()
    assert np.allclose(points["t_crit_s"].to_numpy(), (points["t_crit_index"].to_numpy() - 1) * 0.15)
    assert np.isfinite(points.select("x", "y").to_numpy()).all()

    counts = manifest.counts
    assert manifest.rows == {"windows": 157, "slots": 157, "accepted": len(kept), "critical_points": len(points)}
    assert counts["acceptance_rate"] == pytest.approx(len(kept) / 157)
    assert counts["mean_critical_points"] == pytest.approx(len(points) / len(kept))
    assert sum(counts[f"rejected_{r}"] for r in REASONS[1:]) == 157 - len(kept)
    assert counts["p1_recon_loss_mean"] == pytest.approx(windows["p1_recon_loss"].mean())
    assert counts["p2_recon_loss_mean"] == pytest.approx(windows["p2_recon_loss"].mean())


def test_the_same_config_gives_the_same_tables_and_retries_only_add_acceptances(filtered, tmp_path):
    root, manifest = filtered
    before = {name: (root / "filter" / name).read_bytes() for name in (WINDOWS_FILE, CRITICAL_POINTS_FILE)}
    shutil.rmtree(root / "filter")
    again = run(root, (), ["filter"])
    assert again.fingerprint == manifest.fingerprint
    assert {name: (root / "filter" / name).read_bytes() for name in before} == before

    retried = run(root, ["filter.samples_per_window=2", "filter.max_tries=3"], ["filter"])
    windows, points = tables(root)
    assert len(windows) == 2 * 157 and windows["sample"][:4].to_list() == [0, 1, 0, 1]
    assert windows["tries"].is_between(1, 3).all()
    early = windows.filter(pl.col("tries") < 3)
    assert early["accepted"].all()  # a slot stops drawing early only once accepted
    assert retried.counts["acceptance_rate"] >= manifest.counts["acceptance_rate"]
    accepted = windows.filter(pl.col("accepted"))
    assert set(zip(points["window_id"], points["sample"])) == set(zip(accepted["window_id"], accepted["sample"]))
