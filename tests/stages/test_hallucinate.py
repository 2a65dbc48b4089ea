"""Stage ``hallucinate`` through a small synthetic run with a tiny schedule: outputs, resume, fingerprint."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest
import torch
import zarr
from rich.console import Console
from typer.testing import CliRunner

from lfhcp_data.cli import app
from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.layout import HALLUCINATE_CHECKPOINT, HALLUCINATE_LOG, HALLUCINATOR_MODEL, RECONSTRUCTIONS
from lfhcp_data.models import training
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import plan_stages, run_stages
from lfhcp_data.store.artefact import StageState
from lfhcp_data.store.run import RunDir

TINY = [
    "ingest.synthetic.duration_s=30",
    "hallucinate.n_obstacles=4",
    "hallucinate.phase1_epochs=2",
    "hallucinate.phase2_epochs=3",
    "hallucinate.tau_anneal_epochs=2",
    "hallucinate.batch_size=32",
    "hallucinate.batches_per_epoch=2",
    "hallucinate.checkpoint_every=2",
    "hallucinate.reconstruction_windows=4",
]
STAGES = ["ingest", "window", "hallucinate"]


def options() -> RunOptions:
    return RunOptions(console=Console(quiet=True))


def train(root, overrides=TINY):
    config = load_pipeline("quick", overrides).config
    return run_stages(RunDir(root), config, options(), STAGES)[-1]


pytestmark = [pytest.mark.integration, pytest.mark.usefixtures("one_torch_thread")]  # training h_psi


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("hallucinate")
    return root, train(root)


def test_outputs_of_a_small_run(clean_run):
    root, manifest = clean_run
    out = root / "hallucinate"
    assert {o.path for o in manifest.outputs} >= {
        HALLUCINATOR_MODEL,
        HALLUCINATE_LOG,
        f"{RECONSTRUCTIONS}/zarr.json",
    }
    assert not (out / HALLUCINATE_CHECKPOINT).exists() and all(
        HALLUCINATE_CHECKPOINT not in o.path for o in manifest.outputs
    )
    assert (
        manifest.rows["epochs"] == 5
        and manifest.rows["training_windows"] + manifest.rows["validation_windows"] == 157
    )

    log = pq.read_table(out / HALLUCINATE_LOG).to_pylist()
    assert [row["epoch"] for row in log] == [0, 1, 2, 3, 4] and [row["phase"] for row in log] == [
        1,
        1,
        2,
        2,
        2,
    ]
    assert [row["tau"] for row in log[:2]] == [None, None]
    assert [round(row["tau"], 6) for row in log[2:]] == [2048.0, 0.1, 0.1] and [
        row["hard"] for row in log
    ] == [False] * 4 + [True]
    for row in log:
        for key in (
            "recon_loss",
            "prior_loss",
            "obstacle_overlap_loss",
            "plan_overlap_loss",
            "total_loss",
            "val_recon_loss",
            "lr",
            "wall_time_s",
        ):
            assert row[key] is not None
    assert manifest.counts["final_recon_loss"] == pytest.approx(log[-1]["recon_loss"])

    model = torch.load(out / HALLUCINATOR_MODEL, weights_only=True)
    assert model["config"]["phase2_epochs"] == 3 and set(model) == {
        "format",
        "config",
        "state_dict",
        "phase1_state_dict",
    }

    rec = zarr.open_group(str(out / RECONSTRUCTIONS), mode="r")
    assert rec["plan_pos"].shape == rec["p1_positions"].shape == rec["p2_positions"].shape == (4, 233, 2)
    assert rec["p1_centres"].shape == rec["p2_centres"].shape == (4, 4, 2)
    presence = rec["p2_presence"][:]
    assert (
        presence.shape == (4, 4, 34)
        and ((presence == 0) | (presence == 1)).all()
        and (presence.sum(-1) == 1).all()
    )
    assert (presence.argmax(-1) == rec["p2_t_crit"][:]).all()
    assert manifest.counts["reconstruction_p2_loss_mean"] == pytest.approx(
        float(rec["p2_loss"][:].mean()), rel=1e-5
    )


def test_a_killed_run_resumes_from_its_checkpoint_and_ends_with_the_same_weights(
    clean_run, tmp_path, monkeypatch
):
    root, _ = clean_run
    real = training.Trainer._epoch

    def dies_in_epoch_3(self, epoch):
        if epoch == 3:
            raise KeyboardInterrupt
        return real(self, epoch)

    monkeypatch.setattr(training.Trainer, "_epoch", dies_in_epoch_3)
    with pytest.raises(KeyboardInterrupt):
        train(tmp_path)
    assert (tmp_path / "hallucinate" / HALLUCINATE_CHECKPOINT).is_file()  # written after epoch 1 (every 2)
    config = load_pipeline("quick", TINY).config
    assert (
        next(
            p for p in plan_stages(RunDir(tmp_path), config, options()) if p.stage.name == "hallucinate"
        ).state
        is StageState.PARTIAL
    )

    monkeypatch.setattr(training.Trainer, "_epoch", real)
    resumed = train(tmp_path)
    a = torch.load(root / "hallucinate" / HALLUCINATOR_MODEL, weights_only=True)
    b = torch.load(tmp_path / "hallucinate" / HALLUCINATOR_MODEL, weights_only=True)
    for key in ("state_dict", "phase1_state_dict"):
        assert all(torch.equal(a[key][name], b[key][name]) for name in a[key])
    assert resumed.fingerprint == clean_run[1].fingerprint


def test_a_changed_schedule_retrains_only_hallucinate(clean_run):
    root, _ = clean_run
    config = load_pipeline("quick", [*TINY, "hallucinate.phase2_epochs=4"]).config
    states = {p.stage.name: p.state for p in plan_stages(RunDir(root), config, options())}
    assert states["window"] is StageState.COMPLETE and states["hallucinate"] is StageState.STALE


def test_the_command_needs_its_upstream(tmp_path):
    result = CliRunner().invoke(
        app, ["hallucinate", "--run", str(tmp_path / "r"), "--set", "ingest.synthetic.duration_s=30"]
    )
    assert result.exit_code == 1 and "needs 'window'" in result.output
