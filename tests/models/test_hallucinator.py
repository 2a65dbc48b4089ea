"""The network of docs/method.md section 4: sizes, autoregression, sampling and the time masks."""

from __future__ import annotations

import math

import pytest
import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.models.hallucinator import ONES, Hallucinator, MaskMode, gumbel_softmax, time_masks
from lfhcp_data.models.plans import Plans


def test_paper_network_sizes():
    net = Hallucinator.from_config(HallucinateConfig())
    # 249 -> 123 -> 60 -> 29 steps at stride 2 with kernels 5, 5, 3; 64 channels.
    assert [c.out_channels for c in net.convs] == [16, 32, 64]
    assert [c.kernel_size[0] for c in net.convs] == [5, 5, 3]
    assert net.feature_dim == 64 * 29
    assert len(net.heads) == 10
    # head i sees the features and, per earlier head, its centre (2) and mask (34); gives 4 + 34.
    assert [h.in_features for h in net.heads] == [64 * 29 + 36 * i for i in range(10)]
    assert {h.out_features for h in net.heads} == {38}


def test_shapes_and_masks_of_each_kind(plans: Plans):
    net = Hallucinator(n_obstacles=4)
    windows = plans.encoder[:5]
    for mode in (ONES, MaskMode("soft", 3.0), MaskMode("hard", 0.1), MaskMode("argmax")):
        drawn = net(windows, mode, torch.Generator().manual_seed(0))
        assert drawn.centres.shape == drawn.mu.shape == drawn.log_var.shape == (5, 4, 2)
        assert drawn.logits.shape == drawn.presence.shape == drawn.weights.shape == (5, 4, 34)
        assert torch.allclose(drawn.presence.amax(dim=-1), torch.ones(5, 4))
        assert drawn.t_crit.shape == (5, 4) and drawn.t_crit.dtype == torch.int64
    ones = net(windows, ONES).presence
    assert torch.equal(ones, torch.ones_like(ones))


def test_hard_masks_are_one_hot_with_straight_through_gradients():
    logits = torch.randn(3, 5, 34, generator=torch.Generator().manual_seed(0)).requires_grad_()
    _, presence = time_masks(logits, MaskMode("hard", 0.1), torch.Generator().manual_seed(1))
    assert torch.equal(presence.detach().sum(dim=-1), torch.ones(3, 5))
    assert set(presence.detach().unique().tolist()) == {0.0, 1.0}
    (presence * torch.arange(34.0)).sum().backward()
    assert logits.grad is not None and bool((logits.grad != 0).any())


def test_soft_masks_scale_to_one_and_a_huge_tau_is_almost_always_present():
    logits = torch.randn(2, 3, 34, generator=torch.Generator().manual_seed(0)) * 3
    weights, presence = time_masks(logits, MaskMode("soft", 2048.0), torch.Generator().manual_seed(2))
    assert torch.allclose(weights.sum(dim=-1), torch.ones(2, 3))
    assert float(presence.min()) > 0.99  # at tau 2048 the mask is nearly all ones, as in phase 1
    cold = gumbel_softmax(logits, 0.01, False, torch.Generator().manual_seed(2))
    assert float(cold.amax(dim=-1).min()) > 0.99  # at a tiny tau a soft sample is almost one-hot


def test_gumbel_samples_follow_the_softmax_of_the_logits():
    logits = torch.log(torch.tensor([0.6, 0.3, 0.1])).expand(20000, 3)
    hard = gumbel_softmax(logits, 1.0, True, torch.Generator().manual_seed(3))
    frequency = hard.mean(dim=0)
    assert torch.allclose(frequency, torch.tensor([0.6, 0.3, 0.1]), atol=0.015)


def test_heads_are_autoregressive(plans: Plans):
    """Changing only head 0's noise changes head 1's output, never the other way round."""
    torch.manual_seed(0)
    net = Hallucinator(n_obstacles=3)
    windows = plans.encoder[:2]
    base = net(windows, ONES, torch.Generator().manual_seed(5))
    other = net(windows, ONES, torch.Generator().manual_seed(6))
    assert torch.equal(base.mu[:, 0], other.mu[:, 0])  # head 0 sees no sample
    assert not torch.equal(base.mu[:, 1], other.mu[:, 1])  # head 1 sees head 0's sample


def test_centres_use_the_reparameterisation_with_the_public_clamp(plans: Plans):
    net = Hallucinator(n_obstacles=2)
    with torch.no_grad():
        for head in net.heads:
            head.bias[2:4] = -100.0  # a log-variance far below the clamp
    drawn = net(plans.encoder[:3], ONES, torch.Generator().manual_seed(7))
    assert torch.allclose(drawn.log_var, torch.full_like(drawn.log_var, math.log(1e-6)))
    assert torch.allclose(drawn.centres, drawn.mu, atol=1e-2)  # std 1e-3 m
    drawn.centres.sum().backward()
    assert net.heads[0].weight.grad is not None


def test_bad_input_shape_is_a_value_error():
    with pytest.raises(ValueError, match=r"\(B, 249, 4\)"):
        Hallucinator()(torch.zeros(2, 233, 4))
    with pytest.raises(ValueError, match="temperature"):
        MaskMode("soft", 0.0)
