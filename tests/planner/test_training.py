"""The training loop: the loss, the log, checkpoints, and resume to bit-identical weights (after an
exception mid-run, and after kill -9 of a real process)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import torch

from lfhcp_data.errors import InputError
from lfhcp_data.planner import load_planner, train_planner
from lfhcp_data.planner.evaluation import planner_loss
from lfhcp_data.planner.folder import CHECKPOINT_FILE, LOG_FILE, METRICS_FILE, WEIGHTS_FILE
from lfhcp_data.planner.training import StepReport
from tests.planner.conftest import small_config

REPO = Path(__file__).resolve().parents[2]


def test_loss_sums_v_and_omega_and_averages_the_rest():
    predicted = torch.zeros(2, 3, 4, 2)
    target = torch.zeros(2, 3, 4, 2)
    target[0, 1, 2] = torch.tensor([1.0, 2.0])  # one action off by (1, 2): 1 + 4 = 5 over 2 x 3 x 4 actions
    assert planner_loss(predicted, target).item() == pytest.approx(5 / 24)


class Interrupt(Exception):
    """Stands in for Ctrl-C in the progress callback."""


def stop_at(step: int):
    def on_step(report: StepReport) -> None:
        if report.step == step:
            raise Interrupt

    return on_step


def weights(folder: Path) -> dict[str, torch.Tensor]:
    return torch.load(folder / WEIGHTS_FILE, weights_only=True)


def test_resumed_run_ends_with_the_uninterrupted_weights_bit_for_bit(learnable: str, tmp_path: Path):
    """Interrupted after step 7 (last checkpoint at 4) with a loader worker, resumed without one."""
    config = small_config(steps=12, log_every=2, validate_every=4, checkpoint_every=4, test_batches=1)
    clean = train_planner([learnable], tmp_path / "clean", config)
    with pytest.raises(Interrupt):
        train_planner(
            [learnable],
            tmp_path / "resumed",
            config.model_copy(update={"loader_workers": 1}),
            on_step=stop_at(7),
        )
    assert torch.load(tmp_path / "resumed" / CHECKPOINT_FILE, weights_only=True)["step"] == 4
    again = train_planner([learnable], tmp_path / "resumed", config)
    assert again.resumed_from == 4 and clean.resumed_from == 0
    a, b = weights(tmp_path / "clean"), weights(tmp_path / "resumed")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    log_a, log_b = (pq.read_table(tmp_path / name / LOG_FILE).to_pydict() for name in ("clean", "resumed"))
    for column in ("step", "train_loss", "val_loss", "grad_norm", "lr"):
        assert log_a[column] == pytest.approx(log_b[column], nan_ok=True, rel=0, abs=0)
    assert clean.metrics.to_json() == again.metrics.to_json()
    assert not (tmp_path / "resumed" / CHECKPOINT_FILE).exists()


def test_log_rows_hold_the_schedule(trained):
    out, summary = trained
    log = pq.read_table(out / LOG_FILE).to_pydict()
    assert log["step"] == list(range(10, 101, 10))
    validated = [s for s, v in zip(log["step"], log["val_loss"]) if not math.isnan(v)]
    assert validated == [50, 100]
    assert set(log["lr"]) == {3e-3}
    assert all(0 <= w <= 1 for w in log["data_wait"]) and all(r > 0 for r in log["samples_per_s"])
    assert log["wall_time_s"] == sorted(log["wall_time_s"])
    assert summary.final_val_loss == log["val_loss"][-1]
    assert log["train_loss"][-1] < log["train_loss"][0] / 2


def test_a_checkpoint_of_another_configuration_is_refused(learnable: str, tmp_path: Path):
    with pytest.raises(Interrupt):
        train_planner([learnable], tmp_path, small_config(steps=20, checkpoint_every=10), on_step=stop_at(12))
    with pytest.raises(InputError, match="another planner configuration"):
        train_planner([learnable], tmp_path, small_config(steps=20, checkpoint_every=10, learning_rate=1e-3))


def test_training_leaves_the_callers_generator_alone(learnable: str, tmp_path: Path):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    train_planner(
        [learnable], tmp_path, small_config(steps=2, log_every=1, validate_every=2, checkpoint_every=2)
    )
    assert torch.equal(torch.rand(3), expected)


SCRIPT = """
import sys
from pathlib import Path
import lfhcp_data
import torch
from lfhcp_data.planner import train_planner
sys.path.insert(0, {repo!r})
from tests.planner.conftest import small_config
torch.set_num_threads(1)
train_planner([{url!r}], Path(sys.argv[1]), small_config(steps=60, checkpoint_every=10, validate_every=30, loader_workers=1))
"""


def run(script: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(script), str(out)], cwd=REPO, env={**os.environ, "OMP_NUM_THREADS": "1"}
    )


@pytest.mark.integration
def test_kill_9_then_the_same_call_resumes_to_the_uninterrupted_weights(learnable: str, tmp_path: Path):
    script = tmp_path / "train.py"
    script.write_text(SCRIPT.format(repo=str(REPO), url=learnable))
    assert run(script, tmp_path / "clean").wait(timeout=600) == 0
    victim = run(script, tmp_path / "killed")
    checkpoint = tmp_path / "killed" / CHECKPOINT_FILE
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if checkpoint.is_file() and torch.load(checkpoint, weights_only=True)["step"] >= 20:
            break
        time.sleep(0.2)
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    assert not (tmp_path / "killed" / WEIGHTS_FILE).exists()
    assert run(script, tmp_path / "killed").wait(timeout=600) == 0
    a, b = weights(tmp_path / "clean"), weights(tmp_path / "killed")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert load_planner(tmp_path / "killed").horizon == 5


def test_bf16_mixed_precision_trains_close_to_fp32_and_keeps_fp32_weights(learnable: str, tmp_path: Path):
    """bf16 changes the forward pass's arithmetic, not the recipe: the same data order, weights kept in
    fp32, and a loss curve within bfloat16's ~3 significant digits of fp32's early on."""
    config = small_config(steps=6, log_every=2, validate_every=6, checkpoint_every=6, test_batches=1)
    fp32 = train_planner([learnable], tmp_path / "fp32", config)
    bf16 = train_planner([learnable], tmp_path / "bf16", config.model_copy(update={"precision": "bf16"}))
    w = weights(tmp_path / "bf16")
    assert all(t.dtype == torch.float32 for t in w.values())
    a, b = (pq.read_table(tmp_path / n / LOG_FILE).column("train_loss").to_pylist() for n in ("fp32", "bf16"))
    assert a[0] == pytest.approx(b[0], rel=0.02)  # the first interval: bf16 rounding only
    assert a != b  # the arithmetic did change
    assert all(math.isfinite(x) for x in b) and fp32.resumed_from == bf16.resumed_from == 0


def test_a_snapshot_is_the_planner_a_shorter_schedule_trains_bit_for_bit(learnable: str, tmp_path: Path):
    from lfhcp_data.planner.folder import SNAPSHOTS_DIR

    config = small_config(steps=8, log_every=2, validate_every=4, checkpoint_every=4, test_batches=1)
    train_planner([learnable], tmp_path / "long", config.model_copy(update={"snapshots": (2, 6)}))
    train_planner([learnable], tmp_path / "short", config.model_copy(update={"steps": 6}))
    snapshot = tmp_path / "long" / SNAPSHOTS_DIR / "6"
    a, b = weights(snapshot), weights(tmp_path / "short")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    loaded = load_planner(snapshot)
    assert loaded.config.steps == 6 and loaded.config.snapshots == ()
    assert loaded.config.model_dump(exclude={"steps"}) == config.model_dump(exclude={"steps"})
    assert (tmp_path / "long" / SNAPSHOTS_DIR / "2" / WEIGHTS_FILE).is_file()
    # its test metrics are the shorter schedule's: the same items, the same weights
    snap_metrics = json.loads((snapshot / METRICS_FILE).read_text())
    short_metrics = json.loads((tmp_path / "short" / METRICS_FILE).read_text())
    assert snap_metrics["steps"] == 6 and snap_metrics["test"] == short_metrics["test"]
    listed = pq.read_table(tmp_path / "long" / "manifest.parquet").column("path").to_pylist()
    assert f"{SNAPSHOTS_DIR}/6/{WEIGHTS_FILE}" in listed


@pytest.mark.parametrize("snapshots", [(4, 2), (8,), (3, 3)])
def test_snapshots_must_increase_below_the_schedule(snapshots):
    with pytest.raises(ValueError, match="snapshots"):
        small_config(steps=8, snapshots=snapshots)


def test_a_snapshot_completes_as_the_folder_of_its_shorter_schedule(learnable: str, tmp_path: Path):
    """train-planner's snapshot is a complete artefact with the shorter schedule's fingerprint, so
    evaluate takes it (and would reuse results of the same planner trained on its own)."""
    from lfhcp_data.evaluate.artefact import folder_fingerprint
    from lfhcp_data.planner.artefact import planner_folder
    from lfhcp_data.planner.folder import SNAPSHOTS_DIR
    from lfhcp_data.store.artefact import ArtefactFolder

    config = small_config(steps=8, log_every=2, validate_every=4, checkpoint_every=4, test_batches=1)
    long, _ = planner_folder(
        [learnable], str(tmp_path / "long"), config.model_copy(update={"snapshots": (6,)})
    )
    short, _ = planner_folder([learnable], str(tmp_path / "short"), config.model_copy(update={"steps": 6}))
    snapshot = tmp_path / "long" / SNAPSHOTS_DIR / "6"
    manifest = ArtefactFolder(snapshot).manifest()
    assert manifest is not None and manifest.fingerprint == short.fingerprint != long.fingerprint
    assert manifest.config == short.config and manifest.inputs == short.inputs
    assert manifest.counts["test_loss.planner"] == short.counts["test_loss.planner"]
    assert folder_fingerprint(str(snapshot)) == folder_fingerprint(str(tmp_path / "short"))
