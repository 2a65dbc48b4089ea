"""The loop: it learns, it splits, it flips, and a resumed run ends where an uninterrupted one does."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.models.checkpoint import load_checkpoint, load_model, save_model
from lfhcp_data.models.plans import Plans
from lfhcp_data.models.schedule import epoch_plan
from lfhcp_data.models.training import Trainer, split_windows

TINY = dict(n_obstacles=3, batch_size=16, batches_per_epoch=2, validation_windows=8, checkpoint_every=2)


def test_training_lowers_the_reconstruction_loss_by_half_in_40_steps(plans: Plans):
    """Seeded: 20 phase-1 epochs of 2 steps on 73 windows halve the loss (it falls about 90 %)."""
    config = HallucinateConfig(
        n_obstacles=4,
        phase1_epochs=20,
        phase2_epochs=0,
        tau_anneal_epochs=0,
        batch_size=32,
        batches_per_epoch=2,
        learning_rate=3e-3,
        validation_fraction=0.2,
    )
    log = Trainer(config, plans.take(torch.arange(0, len(plans), 3)), torch.device("cpu")).run().log
    assert sum(row["steps"] for row in log) == 40
    first = log[0]["recon_loss"]
    last = np.mean([row["recon_loss"] for row in log[-3:]])
    assert last <= 0.5 * first, [round(row["recon_loss"], 1) for row in log]
    assert np.mean([row["val_recon_loss"] for row in log[-3:]]) <= 0.5 * first  # held-out windows too


def test_split_is_seeded_disjoint_and_keeps_a_training_window():
    train, val = split_windows(100, 0.1, seed=3)
    assert len(val) == 10 and len(train) == 90 and not set(train) & set(val)
    assert np.array_equal(val, split_windows(100, 0.1, seed=3)[1])
    assert not np.array_equal(val, split_windows(100, 0.1, seed=4)[1])
    assert [len(part) for part in split_windows(2, 0.01, 0)] == [1, 1]
    assert [len(part) for part in split_windows(1, 0.5, 0)] == [1, 0]


def test_flip_mirrors_y_and_vy_everywhere(plans: Plans):
    batch = plans.take(torch.arange(4))
    flip = torch.tensor([True, False, True, False])
    mirrored = batch.flipped(flip)
    for name in ("plan_pos", "plan_vel", "reference_pts"):
        a, b = getattr(batch, name), getattr(mirrored, name)
        assert torch.equal(b[..., 0], a[..., 0])
        assert torch.equal(b[flip, :, 1], -a[flip, :, 1]) and torch.equal(b[~flip, :, 1], a[~flip, :, 1])
    assert torch.equal(mirrored.encoder[flip][..., [1, 3]], -batch.encoder[flip][..., [1, 3]])
    assert torch.equal(mirrored.encoder[..., [0, 2]], batch.encoder[..., [0, 2]])


def test_masks_are_one_hot_after_annealing(plans: Plans):
    config = HallucinateConfig(**TINY, phase1_epochs=1, phase2_epochs=3, tau_anneal_epochs=2)
    trainer = Trainer(config, plans.take(torch.arange(40)), torch.device("cpu"))
    log = trainer.run().log
    assert [(row["phase"], row["hard"]) for row in log] == [(1, False), (2, False), (2, False), (2, True)]
    assert log[1]["tau"] == pytest.approx(2048.0) and log[2]["tau"] == pytest.approx(0.1)
    drawn = trainer.model(plans.encoder[:20], epoch_plan(3, config).mask, torch.Generator().manual_seed(0))
    presence = drawn.presence.detach()
    assert set(presence.unique().tolist()) == {0.0, 1.0}
    assert torch.equal(presence.sum(dim=-1), torch.ones(20, 3))


class _Killed(Exception):
    pass


def test_resume_after_a_kill_gives_the_same_final_weights(plans: Plans, tmp_path):
    """Deterministic mode: killed after epoch 5 (last checkpoint after epoch 4), resumed, identical."""
    config = HallucinateConfig(**TINY, phase1_epochs=3, phase2_epochs=4, tau_anneal_epochs=2)
    subset = plans.take(torch.arange(60))
    clean = Trainer(config, subset, torch.device("cpu"), tmp_path / "clean.pt").run()

    def kill(row):
        if row["epoch"] == 4:
            raise _Killed

    with pytest.raises(_Killed):
        Trainer(config, subset, torch.device("cpu"), tmp_path / "killed.pt").run(kill)
    assert load_checkpoint(tmp_path / "killed.pt").next_epoch == 4  # saved every 2 epochs
    resumed_trainer = Trainer(config, subset, torch.device("cpu"), tmp_path / "killed.pt")
    assert resumed_trainer.next_epoch == 4
    resumed = resumed_trainer.run()

    for a, b in (
        (clean.model.state_dict(), resumed.model.state_dict()),
        (clean.phase1_state, resumed.phase1_state),
    ):
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)

    def comparable(log):
        return [{k: str(v) for k, v in row.items() if k != "wall_time_s"} for row in log]  # str: nan == nan

    assert comparable(clean.log) == comparable(resumed.log)
    assert not all(torch.equal(clean.phase1_state[k], v) for k, v in clean.model.state_dict().items())


def test_model_file_round_trips_with_weights_only(plans: Plans, tmp_path):
    config = HallucinateConfig(**TINY, phase1_epochs=1, phase2_epochs=1, tau_anneal_epochs=1)
    result = Trainer(config, plans.take(torch.arange(20)), torch.device("cpu")).run()
    save_model(tmp_path / "model.pt", config, result.model.state_dict(), result.phase1_state)
    raw = torch.load(tmp_path / "model.pt", weights_only=True)
    assert raw["format"] == "lfhcp-hallucinator/1" and raw["config"]["n_obstacles"] == 3
    trained = load_model(tmp_path / "model.pt")
    assert trained.config == config
    for name, network in (("state_dict", trained.final), ("phase1_state_dict", trained.phase1)):
        assert all(torch.equal(raw[name][k], v) for k, v in network.state_dict().items())
