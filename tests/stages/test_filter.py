"""Stage ``filter`` through a small synthetic run: the two tables agree with each other and the rules."""

from __future__ import annotations

import shutil

import numpy as np
import polars as pl
import pytest
from rich.console import Console

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.kernels.selection_rules import REASONS
from lfhcp_data.layout import CRITICAL_POINTS, FILTER_DRAWS
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store.run import RunDir

TINY = [
    "ingest.synthetic.duration_s=30",
    "hallucinate.n_obstacles=5",
    "hallucinate.phase1_epochs=3",
    "hallucinate.phase2_epochs=3",
    "hallucinate.tau_anneal_epochs=2",
    "hallucinate.batch_size=32",
    "hallucinate.batches_per_epoch=2",
    "hallucinate.reconstruction_windows=2",
    "filter.max_loss_ratio=0.9",
    "filter.batch_windows=64",  # a loose rule, so that a barely trained h passes some
    # the paper's rules (quick takes the public code's): the tests below switch the public ones on themselves
    "filter.loss_ratio=paper",
    "filter.keep_first_obstacle=false",
    "filter.absolute_loss_keep=none",
]
ALL = ["ingest", "window", "hallucinate", "filter"]


def run(root, overrides=(), stages=ALL):
    config = load_pipeline("quick", [*TINY, *overrides]).config
    return run_stages(RunDir(root), config, RunOptions(console=Console(quiet=True)), stages)[-1]


pytestmark = [pytest.mark.integration, pytest.mark.usefixtures("one_torch_thread")]  # training h_psi


@pytest.fixture(scope="module")
def filtered(tmp_path_factory):
    root = tmp_path_factory.mktemp("filter")
    return root, run(root)


def tables(root):
    return pl.read_parquet(root / "filter" / FILTER_DRAWS), pl.read_parquet(root / "filter" / CRITICAL_POINTS)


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
    assert manifest.rows == {
        "windows": 157,
        "slots": 157,
        "accepted": len(kept),
        "critical_points": len(points),
    }
    assert counts["acceptance_rate"] == pytest.approx(len(kept) / 157)
    assert counts["mean_critical_points"] == pytest.approx(len(points) / len(kept))
    assert sum(counts[f"rejected_{r}"] for r in REASONS[1:]) == 157 - len(kept)
    assert counts["p1_recon_loss_mean"] == pytest.approx(windows["p1_recon_loss"].mean())
    assert counts["p2_recon_loss_mean"] == pytest.approx(windows["p2_recon_loss"].mean())


def test_the_same_config_gives_the_same_tables_and_retries_only_add_acceptances(filtered, tmp_path):
    root, manifest = filtered
    before = {name: (root / "filter" / name).read_bytes() for name in (FILTER_DRAWS, CRITICAL_POINTS)}
    shutil.rmtree(root / "filter")
    again = run(root, (), ["filter"])
    assert again.fingerprint == manifest.fingerprint
    assert {name: (root / "filter" / name).read_bytes() for name in before} == before

    retried = run(root, ["filter.draws_per_window=2", "filter.max_tries=3"], ["filter"])
    windows, points = tables(root)
    assert len(windows) == 2 * 157 and windows["sample"][:4].to_list() == [0, 1, 0, 1]
    assert windows["tries"].is_between(1, 3).all()
    early = windows.filter(pl.col("tries") < 3)
    assert early["accepted"].all()  # a slot stops drawing early only once accepted
    assert retried.counts["acceptance_rate"] >= manifest.counts["acceptance_rate"]
    accepted = windows.filter(pl.col("accepted"))
    assert set(zip(points["window_id"], points["sample"])) == set(
        zip(accepted["window_id"], accepted["sample"])
    )


def upstream_copy(root, dest):
    """A run at ``dest`` holding ``root``'s stages up to hallucinate (the module's run is changed by other tests)."""
    for name in ("ingest", "window", "hallucinate"):
        shutil.copytree(root / name, dest / name)
    return dest


def test_the_ratio_column_is_the_paper_ratio_and_the_manifest_counts_the_verdicts_near_the_threshold(
    filtered, tmp_path
):
    copy = upstream_copy(filtered[0], tmp_path / "run")
    manifest = run(copy, (), ["filter"])
    windows, _ = tables(copy)
    ratio = windows["loss_ratio"].to_numpy()
    np.testing.assert_allclose(
        ratio, (windows["final_loss"] / windows["baseline_loss"]).to_numpy(), rtol=1e-12
    )
    assert ((ratio <= 0.9) | ~windows["accepted"].to_numpy()).all()
    offset = np.abs(ratio / 0.9 - 1)
    assert manifest.counts["ratio_within_1pct_of_threshold"] == (offset <= 0.01).sum()
    assert manifest.counts["ratio_within_5pct_of_threshold"] == (offset <= 0.05).sum()


def test_the_public_rules_judge_by_their_own_ratio_and_always_keep_a_first_obstacle(filtered, tmp_path):
    copy = upstream_copy(filtered[0], tmp_path / "run")
    paper = run(upstream_copy(filtered[0], tmp_path / "paper"), (), ["filter"])
    public = ["filter.loss_ratio=public", "filter.keep_first_obstacle=true", "filter.absolute_loss_keep=0.5"]
    run(copy, public, ["filter"])
    windows, _ = tables(copy)
    assert (windows["n_selected"] >= 1).all() and "no_useful_obstacle" not in set(windows["reason"])
    ratio, final = windows["loss_ratio"].to_numpy(), windows["final_loss"].to_numpy()
    judged = windows["reason"].is_in(["accepted", "loss_ratio"]).to_numpy()
    np.testing.assert_array_equal(
        windows["accepted"].to_numpy()[judged], ((ratio <= 0.9) | (final <= 0.5))[judged]
    )
    paper_windows, _ = tables(tmp_path / "paper")
    paper_ratio = paper_windows["loss_ratio"].to_numpy()
    both = np.isfinite(ratio) & np.isfinite(paper_ratio)
    assert both.sum() > 10 and not np.allclose(
        ratio[both], paper_ratio[both]
    )  # positions against the chord, not the paper's ratio
    assert (
        paper.counts["rejected_no_useful_obstacle"] > 0
    )  # the paper's rule does reject some windows keep_first keeps


def test_a_window_stride_evaluates_every_kth_window_and_sample_follows_it(filtered, tmp_path):
    copy = upstream_copy(filtered[0], tmp_path / "run")
    stride = ["filter.window_stride=3", "sample.samples_per_window=2", "sample.random_obstacles=false"]
    result = run(copy, stride, ["filter", "sample"])
    windows, points = tables(copy)
    assert windows["window_id"].to_list() == list(range(0, 157, 3))
    assert set(points["window_id"]) <= set(range(0, 157, 3))
    outcomes = pl.read_parquet(copy / "sample" / "windows.parquet")
    assert outcomes["window_id"].to_list() == list(range(0, 157, 3)) and result.stage == "sample"
    sequences = pl.read_parquet(copy / "sample" / "sequences.parquet")
    assert set(sequences["window_id"]) <= set(range(0, 157, 3))
