"""The dyna-lflh pipeline on the TINY setting: every stage runs, the dataset holds the drawn moving
obstacles as kind = critical rows, it publishes as format v1 saying its method, and coverage and
train-planner accept it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from lfhcp_data.dataset.publish import publish_run
from tests.planner.test_train_planner_cli import SMALL as SMALL_PLANNER
from tests.runs import SMALL, invoke

#: TINY's token schedule on the dyna-lflh pipeline (its N = 3 and S2 = 1 already).
TINY_DYNA = SMALL + [
    f"--set={key}"
    for key in (
        "hallucinate.phase1_epochs=1",
        "hallucinate.phase2_epochs=2",
        "hallucinate.batch_size=16",
        "hallucinate.batches_per_epoch=1",
        "hallucinate.validation_windows=8",
        "hallucinate.reconstruction_windows=2",
        "hallucinate.checkpoint_every=1",
        "filter.absolute_loss_keep=1000",  # a token schedule reconstructs badly: keep its draws
        "render.rows_per_shard=64",
    )
]


@pytest.mark.integration
def test_the_dyna_lflh_pipeline_makes_a_v1_dataset_that_coverage_and_train_planner_accept(tmp_path: Path):
    run = tmp_path / "run"
    result = invoke("generate", "--run", str(run), "--workers", "1", "--pipeline", "dyna-lflh", *TINY_DYNA)
    assert result.exit_code == 0, result.output

    log = pq.read_table(run / "hallucinate" / "training_log.parquet").to_pydict()
    assert log["phase"] == [1, 2, 2] and all(t is None for t in log["tau"]) and not any(log["hard"])

    points = pq.read_table(run / "filter" / "critical_points.parquet").to_pandas()
    draws = pq.read_table(run / "filter" / "windows.parquet").to_pandas()
    assert len(points) == 3 * int(draws["accepted"].sum()) > 0  # every drawn obstacle of an accepted draw
    assert (points["t_crit_index"] == 1).all() and (points["t_crit_s"] == 0).all()
    assert (draws["n_selected"] == 3).all()

    obstacles = pq.read_table(run / "sample" / "obstacles.parquet").to_pandas()
    sequences = pq.read_table(run / "sample" / "sequences.parquet").to_pandas()
    critical = obstacles[obstacles["kind"] == 1]
    assert len(critical) == 3 * int((sequences["kind"] == "critical").sum())
    assert (critical[["ax", "ay", "jx", "jy"]].to_numpy() == 0).all() and (critical["t0"] == 0).all()
    # the rows are the filter's draws: the same centres and velocities, window by window
    first = critical.merge(sequences[["candidate_id", "window_id"]], on="candidate_id")
    joined = first.merge(points, left_on=["window_id", "slot"], right_on=["window_id", "rank"])
    assert len(joined) == len(critical)
    assert np.allclose(joined[["x_x", "y_x", "vx_x", "vy_x"]], joined[["x_y", "y_y", "vx_y", "vy_y"]])

    published = publish_run(run, str(tmp_path / "dest"), "1.0.0", command="test")
    info = json.loads((Path(published.url) / "dataset.json").read_text())
    assert info["format"] == "lfhcp-dataset/1" and info["config"]["hallucinate"]["method"] == "dyna-lflh"
    assert info["counts"]["critical_sequences"] > 0

    scored = invoke("coverage", published.url, "--workers", "1", "--json")
    assert scored.exit_code == 0, scored.output
    assert "dcs" in scored.output.lower()
    small_blocks = (
        "--set=planner.split_block_steps=100"  # a 30 s recording: blocks small enough for three splits
    )
    trained = invoke(
        "train-planner", published.url, "--out", str(tmp_path / "planner"), *SMALL_PLANNER, small_blocks
    )
    assert trained.exit_code == 0, trained.output
