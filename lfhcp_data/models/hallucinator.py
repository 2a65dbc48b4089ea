"""The hallucination network h_psi (docs/method.md section 4): a window in, N obstacles with time masks out.

A Conv1d encoder (channels [16, 32, 64], kernels [5, 5, 3], stride 2, leaky ReLU) reads the
249-step window (x, y, vx, vy, robot frame) as 4 channels. Then N autoregressive linear heads:
head i reads the encoder features and the samples of heads 0 ... i-1 (each sample's centre (2)
and presence mask (34)) and gives mu (2), log-variance (2) and 34 time logits alpha, one per
reference time. The centre is sampled with the reparameterisation trick, mu + exp(log_var / 2) eps;
the log-variance is clamped below (public code: log 1e-6).

Masks (``MaskMode``): phase 1 uses all ones. Phase 2 draws k = GumbelSoftmax(alpha, tau) and uses
m = k / max(k) (soft), or the straight-through one-hot k (hard), whose maximum is already 1, so
the hard mask is k itself and the straight-through gradient reaches every logit.

Conventions taken from the public code (``LfH/model.py``): head i's output is laid out
[mu_x, mu_y, logvar_x, logvar_y, alpha_0 ... alpha_33] (the public code has one Linear for the four
location numbers and one for the 34 logits over the same input, which is the same map); the
autoregressive input carries the sampled centre and the scaled mask, with gradients. The public
code also appends two zeros per head for its unused stage-3 velocities; they change nothing and are
left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import torch
import torch.nn.functional as F
from torch import nn

from lfhcp_data.config.hallucinate import PUBLIC_LOG_VARIANCE_MIN, HallucinateConfig
from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.kernels.windowing import ENCODER_STEPS

INPUT_CHANNELS = 4
"""x, y, vx, vy of the encoder window."""

N_TIMES = N_CONTROL
"""Time logits per obstacle: one per reference time (34)."""

_LOCATION = 4
"""mu (2) and log-variance (2) per head."""


@dataclass(frozen=True)
class MaskMode:
    """How the time masks are made.

    kind: ``ones`` (phase 1: always present), ``soft`` (Gumbel-softmax at temperature tau, scaled
    to a maximum of 1), ``hard`` (one-hot Gumbel-softmax sample, straight-through at tau) or
    ``argmax`` (one-hot at the argmax of the logits, no noise, no gradient).
    """

    kind: Literal["ones", "soft", "hard", "argmax"]
    tau: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("ones", "soft", "hard", "argmax"):
            raise ValueError(f"unknown mask kind {self.kind!r}; use ones, soft, hard or argmax")
        if not self.tau > 0:
            raise ValueError(f"the Gumbel-softmax temperature must be positive, got {self.tau}")


ONES = MaskMode("ones")


@dataclass(frozen=True)
class Hallucination:
    """One draw of N obstacles for each of B windows, robot frame of the window.

    mu, log_var, centres: (B, N, 2) in m, log m^2 and m; logits: (B, N, 34) the time logits alpha;
    weights: (B, N, 34) the Gumbel-softmax sample k (ones under ``ones``); presence: (B, N, 34)
    the mask m in [0, 1] with maximum 1, what the decoder is given.
    """

    mu: torch.Tensor
    log_var: torch.Tensor
    centres: torch.Tensor
    logits: torch.Tensor
    weights: torch.Tensor
    presence: torch.Tensor

    @property
    def t_crit(self) -> torch.Tensor:
        """(B, N) int64: the reference-time index of each obstacle's critical point, argmax of m."""
        return self.presence.argmax(dim=-1)


def gumbel_softmax(
    logits: torch.Tensor, tau: float, hard: bool, generator: torch.Generator | None
) -> torch.Tensor:
    """A Gumbel-softmax sample over the last axis of logits (..., K), drawn from ``generator``.

    Soft: softmax((alpha + g) / tau) with g ~ Gumbel(0, 1). Hard: its one-hot argmax in the forward
    pass with the soft sample's gradient (straight-through).
    """
    exponential = torch.empty_like(logits).exponential_(generator=generator)
    soft = torch.softmax((logits - exponential.log()) / tau, dim=-1)
    if not hard:
        return soft
    one_hot = F.one_hot(soft.argmax(dim=-1), logits.shape[-1]).to(soft.dtype)
    return one_hot - soft.detach() + soft


def time_masks(
    logits: torch.Tensor, mode: MaskMode, generator: torch.Generator | None
) -> tuple[torch.Tensor, torch.Tensor]:
    """The sample k and the mask m, both shaped like logits (..., 34), under ``mode``."""
    if mode.kind == "ones":
        ones = torch.ones_like(logits)
        return ones, ones
    if mode.kind == "argmax":
        one_hot = F.one_hot(logits.argmax(dim=-1), logits.shape[-1]).to(logits.dtype)
        return one_hot, one_hot
    weights = gumbel_softmax(logits, mode.tau, mode.kind == "hard", generator)
    if mode.kind == "hard":
        return weights, weights
    return weights, weights / weights.amax(dim=-1, keepdim=True)


def _conv_length(length: int, kernel: int, stride: int) -> int:
    return (length - kernel) // stride + 1


class Hallucinator(nn.Module):
    """h_psi: windows (B, 249, 4) -> a ``Hallucination`` of ``n_obstacles`` obstacles."""

    def __init__(
        self,
        n_obstacles: int = 10,
        channels: tuple[int, ...] = (16, 32, 64),
        kernels: tuple[int, ...] = (5, 5, 3),
        stride: int = 2,
        log_variance_min: float = PUBLIC_LOG_VARIANCE_MIN,
    ) -> None:
        super().__init__()
        if len(channels) != len(kernels) or not channels:
            raise ValueError(
                f"channels {channels} and kernels {kernels} must be non-empty and of equal length"
            )
        self.n_obstacles = n_obstacles
        self.log_variance_min = log_variance_min
        layers, previous, length = [], INPUT_CHANNELS, ENCODER_STEPS
        for out_channels, kernel in zip(channels, kernels):
            layers.append(nn.Conv1d(previous, out_channels, kernel_size=kernel, stride=stride))
            previous, length = out_channels, _conv_length(length, kernel, stride)
        if length < 1:
            raise ValueError(f"the encoder layers shrink the {ENCODER_STEPS}-step window to nothing")
        self.convs = nn.ModuleList(layers)
        self.feature_dim = previous * length
        per_sample = 2 + N_TIMES  # a previous head's centre and mask
        self.heads = nn.ModuleList(
            nn.Linear(self.feature_dim + per_sample * i, _LOCATION + N_TIMES) for i in range(n_obstacles)
        )

    @property
    def linear_heads(self) -> list[nn.Linear]:
        """The heads as the linear maps they are (``nn.ModuleList`` is typed as holding any Module)."""
        return cast(list[nn.Linear], list(self.heads))

    @classmethod
    def from_config(cls, config: HallucinateConfig, seed: int = 0) -> Hallucinator:
        """The network a ``HallucinateConfig`` describes, initialised as torch does after
        ``torch.manual_seed(seed)``; torch's global RNG is left as it was."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return cls(
                config.n_obstacles,
                config.encoder_channels,
                config.encoder_kernels,
                config.encoder_stride,
                config.log_variance_min,
            )

    def features(self, windows: torch.Tensor) -> torch.Tensor:
        """Encoder features (B, F) of windows (B, 249, 4)."""
        if windows.dim() != 3 or windows.shape[1:] != (ENCODER_STEPS, INPUT_CHANNELS):
            raise ValueError(
                f"windows must have shape (B, {ENCODER_STEPS}, {INPUT_CHANNELS}), got {tuple(windows.shape)}"
            )
        out = windows.transpose(1, 2)
        for conv in self.convs:
            out = F.leaky_relu(conv(out))
        return out.flatten(1)

    def forward(
        self, windows: torch.Tensor, mode: MaskMode = ONES, generator: torch.Generator | None = None
    ) -> Hallucination:
        """Draw N obstacles for each window (B, 249, 4); noise comes from ``generator``."""
        features = self.features(windows)
        # Every head's feature columns in one matrix product (one large GEMM instead of N thin
        # ones); each head then adds its columns over the earlier samples. The same affine maps.
        n_features = self.feature_dim
        heads = self.linear_heads
        stacked = torch.cat([head.weight[:, :n_features] for head in heads])  # (N * 38, F)
        biases = torch.cat([head.bias for head in heads])
        from_features = F.linear(features, stacked, biases).view(len(windows), len(heads), -1)
        previous: list[torch.Tensor] = []
        outputs: dict[str, list[torch.Tensor]] = {
            k: [] for k in ("mu", "log_var", "centres", "logits", "weights", "presence")
        }
        for i, head in enumerate(heads):
            out = from_features[:, i]
            if previous:
                out = out + F.linear(torch.cat(previous, dim=-1), head.weight[:, n_features:])
            mu = out[:, 0:2]
            log_var = out[:, 2:4].clamp(min=self.log_variance_min)
            noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
            centre = mu + torch.exp(0.5 * log_var) * noise
            logits = out[:, _LOCATION:]
            weights, presence = time_masks(logits, mode, generator)
            previous += [centre, presence]
            for key, value in zip(outputs, (mu, log_var, centre, logits, weights, presence)):
                outputs[key].append(value)
        return Hallucination(**{key: torch.stack(values, dim=1) for key, values in outputs.items()})
