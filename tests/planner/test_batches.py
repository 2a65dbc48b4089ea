"""Targets sliced as the public code slices windows; the mirror, clip and noise of the augmentation."""

from __future__ import annotations

import numpy as np
import torch
import zarr

from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.planner.batches import PlannerBatch, augmented, clipped, flipped
from tests.planner.conftest import small_config


def hand_batch(history: int = 5, horizon: int = 5, start: int = 3) -> tuple[PlannerBatch, np.ndarray]:
    """One item cut from a sequence whose cmd[j] = (j, 100 + j), at window start ``start``."""
    cmd = np.stack([np.arange(47.0), 100 + np.arange(47.0)], 1).astype(np.float32)
    past, future = cmd[start : start + history], cmd[start + history : start + history + horizon]
    batch = PlannerBatch(
        torch.zeros(1, history, 720),
        torch.from_numpy(past)[None],
        torch.zeros(1, 2),
        torch.from_numpy(future)[None],
    )
    return batch, cmd


def test_targets_of_position_i_are_the_n_actions_after_its_past_action():
    batch, cmd = hand_batch(history=5, horizon=3, start=7)
    targets = batch.targets()
    assert targets.shape == (1, 5, 3, 2)
    for i in range(5):  # LfD_main.py:166: cmd[:, t+1 : t+1+N] over the window cmd[s : s+L+N]
        assert np.array_equal(targets[0, i].numpy(), cmd[7 + i + 1 : 7 + i + 1 + 3])
    assert targets[0, 0, 0, 0] == 8 and targets[0, 4, 2, 1] == 100 + 14


def test_loader_items_are_the_public_windows(learnable: str):
    """Item at t = the public Single_Render_Dataset window of start s = t - L (dataloader.py:196-216)."""
    data = LfHCPDataset(learnable, "train", history=5, horizon=5)
    group = zarr.open_group(f"{learnable}/dataset.zarr", mode="r")
    index = np.array([0, 1, 37, 38, 100])
    batch = PlannerBatch.from_loader(data.batch(index))
    sequences, steps = data.locate(index)
    for b, (seq, t) in enumerate(zip(sequences, steps)):
        s = t - 5
        scans, cmd, goal = group["scans"][seq] / 1000.0, group["cmd"][seq], group["goal"][seq]
        assert np.allclose(batch.scans[b].numpy(), scans[s + 1 : s + 1 + 5])
        assert np.array_equal(batch.goal[b].numpy(), goal[s + 5])
        window = cmd[s : s + 5 + 5]
        assert np.array_equal(batch.past_actions[b].numpy(), window[:5])
        for i in range(5):
            assert np.array_equal(batch.targets()[b, i].numpy(), window[i + 1 : i + 1 + 5])


def random_batch(seed: int = 0, b: int = 6) -> PlannerBatch:
    g = torch.Generator().manual_seed(seed)
    return PlannerBatch(
        torch.rand(b, 5, 720, generator=g) * 6,
        torch.randn(b, 5, 2, generator=g),
        torch.randn(b, 2, generator=g),
        torch.randn(b, 5, 2, generator=g),
    )


def test_mirror_reverses_beams_and_negates_omega_and_goal_y_of_chosen_items_only():
    batch = random_batch()
    mirror = torch.tensor([True, False, True, False, False, True])
    out = flipped(batch, mirror)
    for i, m in enumerate(mirror.tolist()):
        sign = -1.0 if m else 1.0
        assert torch.equal(out.scans[i], batch.scans[i].flip(-1) if m else batch.scans[i])
        assert torch.equal(out.past_actions[i, :, 0], batch.past_actions[i, :, 0])
        assert torch.equal(out.future_actions[i, :, 0], batch.future_actions[i, :, 0])
        assert torch.equal(out.past_actions[i, :, 1], sign * batch.past_actions[i, :, 1])
        assert torch.equal(out.future_actions[i, :, 1], sign * batch.future_actions[i, :, 1])
        assert torch.equal(out.goal[i], torch.stack([batch.goal[i, 0], sign * batch.goal[i, 1]]))
    twice = flipped(out, mirror)
    for a, b in zip(
        (twice.scans, twice.past_actions, twice.goal, twice.future_actions),
        (batch.scans, batch.past_actions, batch.goal, batch.future_actions),
    ):
        assert torch.equal(a, b)


def test_clip_caps_ranges_at_the_maximum_only():
    batch = random_batch()
    out = clipped(batch, 5.0)
    assert out.scans.max() == 5.0
    keep = batch.scans <= 5.0
    assert torch.equal(out.scans[keep], batch.scans[keep])
    assert torch.equal(out.past_actions, batch.past_actions)


def test_augmentation_without_mirror_or_noise_is_the_clip():
    batch = random_batch()
    out = augmented(
        batch, small_config(flip_probability=0.0, noise_sigma=0.0), torch.Generator().manual_seed(0)
    )
    assert torch.equal(out.scans, clipped(batch, 5.0).scans)
    assert torch.equal(out.goal, batch.goal)


def test_augmentation_mirrors_about_p_of_the_items_and_adds_sigma_noise_after_the_clip():
    b = 4000
    scans = torch.full((b, 5, 720), 7.0)
    scans[:, :, :360] = 1.0  # the left half near: a mirrored item has it on the right
    batch = PlannerBatch(scans, torch.ones(b, 5, 2), torch.ones(b, 2), torch.ones(b, 5, 2))
    out = augmented(
        batch, small_config(flip_probability=0.3, noise_sigma=0.03), torch.Generator().manual_seed(1)
    )
    mirrored = out.goal[:, 1] < 0
    assert torch.equal(mirrored, out.future_actions[:, 0, 1] < 0)
    assert torch.equal(
        mirrored, out.scans[:, 0, :360].mean(-1) > 3
    )  # beams reversed exactly where omega flipped
    share = mirrored.double().mean().item()
    assert abs(share - 0.3) < 4 * (0.3 * 0.7 / b) ** 0.5  # binomial, 4 sigma
    far = torch.where(mirrored[:, None, None], out.scans[..., :360], out.scans[..., 360:])
    noise = far - 5.0  # clipped from 7 m to 5 m, then noised
    assert abs(noise.mean().item()) < 1e-3
    assert abs(noise.std().item() - 0.03) < 0.03 * 0.01
