"""h_psi of Dyna-LfLH (docs/method.md section 12): a window in, N obstacles with a position and a velocity out.

The encoder is LfH-CP's (``Hallucinator.features``: Conv1d channels [16, 32, 64], kernels
[5, 5, 3], stride 2, leaky ReLU over the 249-step window). Head i reads the encoder features and
the samples of heads 0 ... i-1 (each one's centre (2) and velocity (2)) and gives, in the public
code's layout ``view(B, -1, 2, Dy)`` (``LfH/model.py:239-243, 303-308`` of ``Saadmaghani/LfH-CP``),
[mu_x, mu_y, logvar_x, logvar_y] of the location and [vmu_x, vmu_y, vlogvar_x, vlogvar_y] of the
velocity: one Linear of 8 outputs, the same map as the public code's location head (``fcs``) and
motion head (``motion_heads``, ``:122, 147``) over the same input. Both are sampled with the
reparameterisation trick, log-variances clamped below at log 1e-6 (``:243, 307``).

Static draws (``moving=False``, the public training stages 1 and 2) give velocity 0 and feed zeros
forward, as the public code does without its motion head (``:180-183, 296-298``). The public
autoregressive input also carries each head's time mask (``:211``); without a time head that mask
is a constant and is left out (a constant input only adds to the bias).

The rollout (``rollout``) is ``LfH/model.py:562-575``: centre at reference time t = loc + vel (t - t0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import torch
from torch import nn

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.config.hallucinate import PUBLIC_LOG_VARIANCE_MIN
from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.models.hallucinator import Hallucinator

_HEAD_OUT = 8
"""mu (2), log-variance (2), velocity mu (2), velocity log-variance (2) per head."""
_PER_SAMPLE = 4
"""What a head passes on to the later ones: its centre (2) and velocity (2)."""


@dataclass(frozen=True)
class MotionDraw:
    """One draw of N obstacles for each of B windows, robot frame of the window.

    mu, log_var, centres: (B, N, 2) m, log m^2, m: the location at t0; vel_mu, vel_log_var,
    velocities: (B, N, 2) m/s, log (m/s)^2, m/s (all zeros in a static draw).
    """

    mu: torch.Tensor
    log_var: torch.Tensor
    centres: torch.Tensor
    vel_mu: torch.Tensor
    vel_log_var: torch.Tensor
    velocities: torch.Tensor


def reference_time_axis(knot_dt: float, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """The 34 reference times (k - 1) knot_dt, k = 0 ... 33 (s), as ``kernels.bspline.reference_times``."""
    return (torch.arange(N_CONTROL, dtype=dtype, device=device) - 1) * knot_dt


def rollout(centres: torch.Tensor, velocities: torch.Tensor, times: torch.Tensor, t0: float) -> torch.Tensor:
    """Centres (B, N, 34, 2) m at the reference times (34,) s: loc + vel (t - t0).

    centres, velocities (B, N, 2) m and m/s; t0 s, the time at which an obstacle is at ``centres``.
    """
    offsets = (times - t0)[None, None, :, None]
    return centres[:, :, None] + velocities[:, :, None] * offsets


class MotionHallucinator(nn.Module):
    """h_psi with a velocity head: windows (B, 249, 4) -> a ``MotionDraw`` of ``n_obstacles`` obstacles."""

    def __init__(
        self,
        n_obstacles: int = 3,
        channels: tuple[int, ...] = (16, 32, 64),
        kernels: tuple[int, ...] = (5, 5, 3),
        stride: int = 2,
        log_variance_min: float = PUBLIC_LOG_VARIANCE_MIN,
    ) -> None:
        super().__init__()
        self.encoder = Hallucinator(n_obstacles, channels, kernels, stride, log_variance_min)
        self.encoder.heads = nn.ModuleList()  # the LfH-CP heads are replaced by these
        self.n_obstacles, self.log_variance_min = n_obstacles, log_variance_min
        self.heads = nn.ModuleList(
            nn.Linear(self.encoder.feature_dim + _PER_SAMPLE * i, _HEAD_OUT) for i in range(n_obstacles)
        )

    @classmethod
    def from_config(cls, config: DynaLfLHConfig, seed: int = 0) -> MotionHallucinator:
        """The network a ``DynaLfLHConfig`` describes, initialised as torch does after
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

    def _sample(
        self, mean: torch.Tensor, log_var: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        log_var = log_var.clamp(min=self.log_variance_min)
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype, device=mean.device)
        return log_var, mean + torch.exp(0.5 * log_var) * noise

    def forward(
        self, windows: torch.Tensor, moving: bool = True, generator: torch.Generator | None = None
    ) -> MotionDraw:
        """Draw N obstacles for each window (B, 249, 4); noise comes from ``generator``.

        A static draw (``moving=False``) draws no velocity noise and gives velocity 0."""
        features = self.encoder.features(windows)
        previous: list[torch.Tensor] = []
        outputs: dict[str, list[torch.Tensor]] = {
            k: [] for k in ("mu", "log_var", "centres", "vel_mu", "vel_log_var", "velocities")
        }
        for head in cast(list[nn.Linear], list(self.heads)):
            out = head(torch.cat([features, *previous], dim=-1))
            mu = out[:, 0:2]
            log_var, centre = self._sample(mu, out[:, 2:4], generator)
            if moving:
                vel_mu = out[:, 4:6]
                vel_log_var, velocity = self._sample(vel_mu, out[:, 6:8], generator)
            else:
                vel_mu = vel_log_var = velocity = torch.zeros_like(mu)
            previous += [centre, velocity]
            for key, value in zip(outputs, (mu, log_var, centre, vel_mu, vel_log_var, velocity)):
                outputs[key].append(value)
        return MotionDraw(**{key: torch.stack(values, dim=1) for key, values in outputs.items()})
