"""MotionPlannerTransformer: shapes, the exact parameter count, causality, the public module names, and
the fast scan encoder against the public Conv/ReLU/MaxPool stack."""

from __future__ import annotations

import pytest
import torch
from torch.autograd import gradcheck

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.planner.model import MotionPlannerTransformer, parameter_count
from lfhcp_data.planner.scan_encoder import pooled_features


def linear(i: int, o: int) -> int:
    return i * o + o


def test_parameter_count_at_the_paper_sizes_is_the_hand_count():
    conv = (1 * 16 * 5 + 16) + (16 * 32 * 5 + 32)
    scan = linear(32, 256) + 2 * 256  # projection + LayerNorm
    past_action = linear(2, 256)
    encoder_layer = (
        linear(256, 3 * 256) + linear(256, 256) + linear(256, 256) + linear(256, 256) + 2 * 2 * 256
    )
    goal = linear(2, 64) + linear(64, 64)
    head = linear(320, 128) + linear(128, 128) + linear(128, 2 * 5)
    hand = conv + scan + past_action + 2 * encoder_layer + goal + head
    assert hand == 867_210
    assert parameter_count(MotionPlannerTransformer(PlannerConfig())) == hand


@pytest.mark.parametrize(("history", "horizon"), [(5, 5), (3, 10), (20, 1)])
def test_output_is_batch_positions_horizon_actions(history: int, horizon: int):
    model = MotionPlannerTransformer(PlannerConfig(history=history, horizon=horizon)).eval()
    out = model(torch.rand(3, history, 720) * 5, torch.randn(3, history, 2), torch.randn(3, 2))
    assert out.shape == (3, history, horizon, 2)
    assert out.dtype == torch.float32


def test_state_dict_keys_are_the_public_modules():
    keys = set(MotionPlannerTransformer(PlannerConfig()).state_dict())
    expected = {
        "lidar_cnn.0.weight",
        "lidar_cnn.0.bias",
        "lidar_cnn.2.weight",
        "lidar_cnn.2.bias",
        "lidar_proj.weight",
        "lidar_proj.bias",
        "lidar_norm.weight",
        "lidar_norm.bias",
        "cmd_projection.weight",
        "cmd_projection.bias",
        "pos_encoder.pe",
        "goal_mlp.0.weight",
        "goal_mlp.0.bias",
        "goal_mlp.2.weight",
        "goal_mlp.2.bias",
        *(f"action_head.{i}.{p}" for i in (0, 3, 6) for p in ("weight", "bias")),
    }
    layer = {
        "self_attn.in_proj_weight",
        "self_attn.in_proj_bias",
        "self_attn.out_proj.weight",
        "self_attn.out_proj.bias",
        "linear1.weight",
        "linear1.bias",
        "linear2.weight",
        "linear2.bias",
        "norm1.weight",
        "norm1.bias",
        "norm2.weight",
        "norm2.bias",
    }
    expected |= {f"transformer.layers.{i}.{k}" for i in (0, 1) for k in layer}
    assert keys == expected


def test_a_later_scan_or_action_changes_no_earlier_position():
    torch.manual_seed(0)
    model = MotionPlannerTransformer(PlannerConfig()).eval()
    scans, past, goal = torch.rand(4, 5, 720) * 5, torch.randn(4, 5, 2), torch.randn(4, 2)
    changed_scans, changed_past = scans.clone(), past.clone()
    changed_scans[:, 3] = torch.rand(4, 720) * 5
    changed_past[:, 4] = torch.randn(4, 2)
    with torch.no_grad():
        before = model(scans, past, goal)
        after = model(changed_scans, changed_past, goal)
    assert torch.equal(before[:, :3], after[:, :3])
    assert not torch.allclose(before[:, 3:], after[:, 3:])


def test_the_goal_reaches_every_position():
    torch.manual_seed(0)
    model = MotionPlannerTransformer(PlannerConfig()).eval()
    scans, past = torch.rand(2, 5, 720) * 5, torch.randn(2, 5, 2)
    with torch.no_grad():
        a, b = (
            model(scans, past, torch.tensor([[1.0, 0.0]] * 2)),
            model(scans, past, torch.tensor([[0.0, 1.0]] * 2)),
        )
    assert all(not torch.allclose(a[:, t], b[:, t]) for t in range(5))


@pytest.mark.parametrize(("channels", "kernel"), [((16, 32), 5), ((4,), 3), ((3, 4, 5), 3), ((2, 3), 1)])
def test_pooled_features_equal_the_public_conv_relu_maxpool_stack_and_its_gradients(
    channels: tuple[int, ...], kernel: int
):
    torch.manual_seed(1)
    model = MotionPlannerTransformer(PlannerConfig(cnn_channels=channels, cnn_kernel=kernel)).double()
    scans = torch.rand(6, 40, dtype=torch.float64) * 5
    scans[0] = 5.0  # a scan with no return: every beam ties
    scans[1, :3] = 0.2  # a close obstacle at the edge, where the zero padding matters
    params = [p for conv in model.convolutions for p in conv.parameters()]
    public = model.lidar_cnn(scans.unsqueeze(1)).squeeze(-1)
    ours = pooled_features(model.convolutions, scans)
    assert torch.allclose(ours, public, rtol=0, atol=1e-12)
    for a, b in zip(
        torch.autograd.grad(public.square().sum(), params), torch.autograd.grad(ours.square().sum(), params)
    ):
        assert torch.allclose(a, b, rtol=1e-10, atol=1e-12)


def test_pooled_features_pass_gradcheck():
    torch.manual_seed(2)
    model = MotionPlannerTransformer(PlannerConfig(cnn_channels=(3, 4), cnn_kernel=5)).double()
    scans = torch.rand(5, 30, dtype=torch.float64) * 5
    params = tuple(p for conv in model.convolutions for p in conv.parameters())
    assert gradcheck(lambda *_: pooled_features(model.convolutions, scans), params)


def test_even_kernels_and_indivisible_heads_are_refused():
    with pytest.raises(ValueError, match="odd"):
        PlannerConfig(cnn_kernel=4)
    with pytest.raises(ValueError, match="divisible by heads"):
        PlannerConfig(embed_dim=30, heads=4)
    with pytest.raises(ValueError, match="47 scans"):
        PlannerConfig(history=40, horizon=10)


@pytest.mark.parametrize(
    "sizes",
    [
        {},
        dict(embed_dim=32, feedforward=64, cnn_channels=(8, 16)),
        dict(
            cnn_channels=(3, 5, 7),
            cnn_kernel=9,
            embed_dim=60,
            heads=3,
            feedforward=30,
            layers=3,
            history=7,
            horizon=3,
        ),
        dict(embed_dim=6, heads=2, feedforward=3, layers=1, cnn_channels=(1,)),
    ],
)
def test_the_configured_parameter_count_is_the_built_networks(sizes):
    config = PlannerConfig(**sizes)
    assert config.parameters() == parameter_count(MotionPlannerTransformer(config))


def test_the_training_memory_estimate_bounds_what_autograd_keeps():
    """training_bytes is above what autograd keeps in a forward pass (torch's saved-tensor hooks, weights
    included) plus gradients and Adam's moments, and within 8 times it (it also counts backward's gradients
    and the CNN's pass over every beam)."""
    config = PlannerConfig(batch_size=16, cnn_channels=(8, 16, 32), layers=3, history=6, horizon=4)
    model = MotionPlannerTransformer(config)
    storages: dict[int, int] = {}

    def keep(tensor: torch.Tensor) -> torch.Tensor:
        storage = tensor.untyped_storage()
        storages[storage.data_ptr()] = storage.nbytes()
        return tensor

    b, length = config.batch_size, config.history
    with torch.autograd.graph.saved_tensors_hooks(keep, lambda tensor: tensor):
        model(torch.rand(b, length, 720) * 5, torch.randn(b, length, 2), torch.randn(b, 2))
    saved = sum(storages.values()) + 3 * 4 * config.parameters()
    assert saved < config.training_bytes() < 8 * saved


def test_sizes_no_machine_trains_are_refused_at_the_key_to_lower():
    with pytest.raises(ValueError, match="parameters") as caught:
        PlannerConfig(embed_dim=4096)
    assert caught.value.errors()[0]["loc"] == ("embed_dim",)
    with pytest.raises(ValueError, match="GiB") as caught:
        PlannerConfig(batch_size=65_536)
    assert caught.value.errors()[0]["loc"] == ("batch_size",)
    for channels in ((-1,), (0, 16), (1_000_000_000,)):
        with pytest.raises(ValueError, match="cnn_channels"):
            PlannerConfig(cnn_channels=channels)
    assert PlannerConfig(layers=64).parameters() < 100_000_000  # each key's maximum alone still fits
