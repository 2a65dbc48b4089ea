"""Random decoder problems that look like training batches, for tests, the oracle and benchmarks.

A problem is a unicycle path sampled at the 34 reference times (speed 0.3-1.2 m/s, the Jackal's
range; a slowly varying turn rate; a little jitter) and N circles of radius 0.4-0.6 m: most placed
near a reference point (within 1.1 m), some far from it (2.5-6 m), some overlapping an earlier one. Presence is all
ones, one-hot at a time near where the obstacle was placed, or a soft Gumbel-softmax mask scaled
to a maximum of 1 (as ``m = k / max(k)`` in docs/method.md section 4). Moving obstacles follow
``S + V (t - t_crit)`` with speed 1-2 m/s (docs/method.md section 6).
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import torch

from lfhcp_data.kernels.bspline import KNOT_DT, N_CONTROL

PresenceKind = Literal["ones", "one_hot", "soft"]


class DecoderProblem(NamedTuple):
    """Inputs of ``lfhcp_data.kernels.decoder.solve``: reference_pts (B, 34, 2); obstacle_centres
    (B, N, 2), or (B, N, 34, 2) when moving; obstacle_radii (B, N); presence (B, N, 34)."""

    reference_pts: torch.Tensor
    obstacle_centres: torch.Tensor
    obstacle_radii: torch.Tensor
    presence: torch.Tensor


def random_problems(
    batch: int,
    n_obstacles: int,
    presence: PresenceKind = "soft",
    *,
    moving: bool = False,
    seed: int = 0,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str = "cpu",
) -> DecoderProblem:
    """Draw ``batch`` problems with ``n_obstacles`` obstacles each, reproducibly from ``seed``."""
    gen = torch.Generator().manual_seed(seed)

    def uniform(low: float, high: float, *shape: int) -> torch.Tensor:
        return low + (high - low) * torch.rand(*shape, generator=gen, dtype=torch.float64)

    times = (torch.arange(N_CONTROL, dtype=torch.float64) - 1.0) * KNOT_DT  # (34,) -0.15 ... 4.8 s
    speed = uniform(0.3, 1.2, batch, 1)
    turn = uniform(-0.5, 0.5, batch, 1) + uniform(-0.15, 0.15, batch, 1) * times
    heading = torch.cumsum(turn * KNOT_DT, dim=1)
    heading = heading - heading[:, 1:2]
    step = speed[..., None] * KNOT_DT * torch.stack((torch.cos(heading), torch.sin(heading)), dim=-1)
    path = torch.cumsum(step, dim=1)
    path = path - path[:, 1:2]
    reference = path + 0.02 * torch.randn(batch, N_CONTROL, 2, generator=gen, dtype=torch.float64)

    anchor = torch.randint(1, N_CONTROL - 1, (batch, n_obstacles), generator=gen)
    kind = torch.rand(batch, n_obstacles, generator=gen)
    distance = torch.where(
        kind < 0.6, uniform(0.0, 1.1, batch, n_obstacles), uniform(2.5, 6.0, batch, n_obstacles)
    )
    angle = uniform(-math.pi, math.pi, batch, n_obstacles)
    offset = distance[..., None] * torch.stack((torch.cos(angle), torch.sin(angle)), dim=-1)
    centres = torch.gather(reference, 1, anchor[..., None].expand(-1, -1, 2)) + offset
    # Overlapping: the obstacle sits within 0.6 m of the previous one (0.85 of the draws after the first).
    overlap = (kind >= 0.85) & (torch.arange(n_obstacles)[None] > 0)
    near_previous = (
        torch.roll(centres, 1, dims=1)
        + 0.6 * torch.rand(batch, n_obstacles, 1, generator=gen) * offset.sign()
    )
    centres = torch.where(overlap[..., None], near_previous, centres)
    radii = uniform(0.4, 0.6, batch, n_obstacles)

    critical = (anchor + torch.randint(-2, 3, (batch, n_obstacles), generator=gen)).clamp(0, N_CONTROL - 1)
    index = torch.arange(N_CONTROL, dtype=torch.float64)
    if presence == "ones":
        mask = torch.ones(batch, n_obstacles, N_CONTROL, dtype=torch.float64)
    elif presence == "one_hot":
        mask = (index[None, None] == critical[..., None]).to(torch.float64)
    elif presence == "soft":
        width = uniform(1.0, 8.0, batch, n_obstacles, 1)
        logits = -(((index[None, None] - critical[..., None]) / width) ** 2)
        gumbel = -torch.log(
            -torch.log(torch.rand(batch, n_obstacles, N_CONTROL, generator=gen).clamp(1e-12, 1.0))
        )
        tau = uniform(0.3, 3.0, batch, n_obstacles, 1)
        k = torch.softmax((logits * 4.0 + gumbel) / tau, dim=-1)
        mask = k / k.amax(dim=-1, keepdim=True)
    else:
        raise ValueError(f"presence must be 'ones', 'one_hot' or 'soft', got {presence!r}")

    if moving:
        obstacle_speed = uniform(1.0, 2.0, batch, n_obstacles, 1)
        direction = uniform(-math.pi, math.pi, batch, n_obstacles)
        velocity = obstacle_speed * torch.stack((torch.cos(direction), torch.sin(direction)), dim=-1)
        t_crit = times[critical]
        centres = centres[:, :, None] + velocity[:, :, None] * (
            times[None, None, :, None] - t_crit[..., None, None]
        )

    return DecoderProblem(*(t.to(dtype=dtype, device=device) for t in (reference, centres, radii, mask)))
