"""The decoder's objective, its gradient and its generalised Hessian (docs/method.md section 3).

For control points Q (B, C, 2), C = 34, and raw differences dQ, d2Q, d3Q of Q along the points:

    f(Q) = ls * (sum (d2Q)^2 + sum (d3Q)^2)
         + lc * sum_slots max(0, h)^2,                 h = clr + p - <Q_i, d>
         + lf * (sum max(0, |v| - vmax)^2 / dt^2 + sum max(0, |a| - amax)^2)

with v = dQ / dt and a = d2Q / dt^2 per axis. Written in raw differences both limit terms are
``lf / dt^4 * sum max(0, |dQ| - vmax dt)^2`` and ``lf / dt^4 * sum max(0, |d2Q| - amax dt^2)^2``.
Every hinge is thus "w times the squared excess of a linear function of Q beyond a band": the K
collision slots (off for h <= 0), then the 2 (C-1) velocity and 2 (C-2) acceleration differences
(off for |d| <= limit), M hinges in all, handled as one (B, M) array of values. f is convex and
piecewise quadratic; on each piece (a fixed set of hinges with non-zero excess) its Hessian is
constant.

Points travel flattened point-major, ``q[b, 2 i + axis]`` (B, 2C), so that a difference along
the points is a difference of entries two apart; the free variables are q[:, 2:-2] (2F of them,
F = C - 2 points). The Hessian is a band matrix of half-bandwidth 6 in that order, stored per sample
as ``bands[b, 7 m + r] = H_b[m + r, m]`` (B, 7 * 2F): LAPACK's lower band storage, column by
column (``linalg``).
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
import torch

from lfhcp_data.kernels.decoder import linalg
from lfhcp_data.kernels.decoder.linalg import BANDS
from lfhcp_data.kernels.decoder.params import DecoderParams
from lfhcp_data.kernels.decoder.terms import Terms


class Slots(NamedTuple):
    """The collision slots of ``Terms`` with the indices the solver uses, K slots per sample.

    direction (B, 2K): d of every slot, flattened; offset (B, K): clr + p (both differentiable);
    point_index (B, 2K) int64: 2 * point + axis, the slot's entries in the flattened points;
    band_index (B, 3K) int64: where the slot's d d^T block (xx, yy, xy) lands in the flattened
    bands, 0 for slots at a pinned point; outer (B, K, 3): d_x^2, d_y^2, d_x d_y, zero at pinned
    points (constant, no gradient).
    """

    direction: torch.Tensor
    offset: torch.Tensor
    point_index: torch.Tensor
    band_index: torch.Tensor
    outer: torch.Tensor


def slots(terms: Terms, n_control: int) -> Slots:
    """Index the slots of terms for C = n_control control points."""
    point = terms.point
    axis = torch.arange(2, device=point.device)
    point_index = (2 * point[..., None] + axis).flatten(1)
    interior = ((point > 0) & (point < n_control - 1)).to(terms.direction.dtype)
    column = 2 * (point - 1)  # the slot's x variable among the free ones
    band_index = torch.stack((BANDS * column, BANDS * (column + 1), BANDS * column + 1), dim=-1)
    band_index = (band_index * interior[..., None].to(torch.int64)).flatten(1)
    d = terms.direction.detach()
    outer = torch.stack((d[..., 0] * d[..., 0], d[..., 1] * d[..., 1], d[..., 0] * d[..., 1]), dim=-1)
    return Slots(
        terms.direction.flatten(1), terms.offset, point_index, band_index, outer * interior[..., None]
    )


def select(slot: Slots, index: torch.Tensor) -> Slots:
    """The slots of the samples in index (k,)."""
    return Slots(*(t.index_select(0, index) for t in slot))


class Residuals(NamedTuple):
    """What f is built from, for flattened points (B, 2C): the raw differences per axis vel
    (B, 2(C-1)), acc (B, 2(C-2)) and jerk (B, 2(C-3)) in m, flattened like the points, and values
    (B, M): every hinge's linear function (the collision hinges h, then the velocity and
    acceleration differences)."""

    vel: torch.Tensor
    acc: torch.Tensor
    jerk: torch.Tensor
    values: torch.Tensor


class Operators(NamedTuple):
    """Constant arrays for C control points and one configuration (cached per dtype and device).

    The gradient of the free points, less the collision push, is ``deviation @ grad_smooth +
    limit excess @ grad_limit``: grad_smooth (2C, 2F) holds 2 ls (D2^T D2 + D3^T D3) per axis,
    applied to the deviation of the points from the straight line (on which it vanishes, so no
    metres cancel against millimetres); grad_limit (4C - 6, 2F) holds 2 lf/dt^4 D1^T and D2^T per
    axis. smooth_bands (7 * 2F,): the smoothness Hessian of the free points in flattened band
    storage; smooth_factor: its ``linalg`` factor (batch of one), the factor of every sample with
    no active hinge.
    """

    grad_smooth: torch.Tensor
    grad_limit: torch.Tensor
    smooth_bands: torch.Tensor
    smooth_factor: torch.Tensor


def limit_weight(config: DecoderParams) -> float:
    """lf / dt^4: the weight of both limit hinges in raw differences (1/m^2 of objective)."""
    return config.feasibility_weight / config.knot_dt**4


def limits(config: DecoderParams) -> tuple[float, float]:
    """The limits in raw differences: vmax dt and amax dt^2 (m)."""
    return config.max_velocity * config.knot_dt, config.max_acceleration * config.knot_dt**2


def _to_bands(hessian: np.ndarray) -> np.ndarray:
    """Flattened lower band storage (7 n,) of a symmetric (n, n) matrix of half-bandwidth <= 6."""
    n = hessian.shape[0]
    bands = np.zeros((n, BANDS))
    for r in range(BANDS):
        bands[: n - r, r] = np.diagonal(hessian, -r)
    return bands.reshape(-1)


@lru_cache(maxsize=16)
def operators(n_control: int, config: DecoderParams, dtype: torch.dtype, device: torch.device) -> Operators:
    """Build, and cache, the ``Operators`` of n_control points."""
    eye = np.eye(n_control)
    d1, d2, d3 = (np.diff(eye, n, axis=0) for n in (1, 2, 3))
    per_axis = np.eye(2)
    smooth = 2.0 * config.smoothness_weight * (d2.T @ d2 + d3.T @ d3)
    weight = 2.0 * limit_weight(config)
    # Gradient rows act on the flattened points and on the limit excesses flattened the same way.
    grad_smooth = np.kron(smooth[1:-1], per_axis).T
    grad_limit = np.concatenate(
        [np.kron(b[1:-1], per_axis).T for b in (weight * d1.T, weight * d2.T)], axis=0
    )
    smooth_bands = _to_bands(np.kron(smooth[1:-1, 1:-1], per_axis))

    def tensor(x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x, dtype=dtype, device=device)

    bands = tensor(smooth_bands)
    factor, _ = linalg.factorize(bands.reshape(1, -1).clone())
    return Operators(tensor(grad_smooth), tensor(grad_limit), bands, factor)


@lru_cache(maxsize=64)
def hinge_bands(
    n_slots: int, n_control: int, config: DecoderParams, dtype: torch.dtype, device: torch.device
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per hinge, the band [lower, upper] inside which it is off, and its weight w: three (M,) tensors."""
    v_lim, a_lim = limits(config)
    limit = np.concatenate((np.full(2 * (n_control - 1), v_lim), np.full(2 * (n_control - 2), a_lim)))
    lower = np.concatenate((np.full(n_slots, -np.inf), -limit))
    upper = np.concatenate((np.zeros(n_slots), limit))
    weight = np.concatenate(
        (np.full(n_slots, config.collision_weight), np.full(limit.shape, limit_weight(config)))
    )

    def tensor(values: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(values, dtype=dtype, device=device)

    return tensor(lower), tensor(upper), tensor(weight)


def apply_rows(matrix: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """matrix (R, L) applied along the point axis of points (B, L, 2): (B, R, 2).

    Written as one (2B, L) x (L, R) GEMM; ``matrix @ points`` would broadcast matrix over the
    batch and run B small products.
    """
    batch, length, width = points.shape
    rows = points.transpose(1, 2).reshape(batch * width, length) @ matrix.T
    return rows.reshape(batch, width, matrix.shape[0]).transpose(1, 2)


def _bands_of(res: Residuals, config: DecoderParams) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``hinge_bands`` for the hinges of res."""
    n_slots = res.values.shape[1] - res.vel.shape[1] - res.acc.shape[1]
    return hinge_bands(n_slots, res.vel.shape[1] // 2 + 1, config, res.values.dtype, res.values.device)


def residuals(points: torch.Tensor, slot: Slots, shift: torch.Tensor | None) -> Residuals:
    """Differences and hinge values of flattened points (B, 2C), plus shift (B, M) if given.

    With shift = ``hinge_shift(slot)`` and the control points, values are the hinges of f; the
    Newton iteration passes deviations from the straight line and the values of that line.
    """
    vel = points[:, 2:] - points[:, :-2]
    acc = vel[:, 2:] - vel[:, :-2]
    jerk = acc[:, 2:] - acc[:, :-2]
    product = slot.direction * points.gather(1, slot.point_index)
    along = product[:, 0::2] + product[:, 1::2]  # <Q_i, d> (a sum over a last axis of 2 is slow)
    values = torch.cat((-along, vel, acc), dim=1)
    return Residuals(vel, acc, jerk, values if shift is None else values + shift)


def hinge_shift(slot: Slots, n_control: int) -> torch.Tensor:
    """The constant part of every hinge's value, clr + p for the slots and 0 for the limits: (B, M)."""
    return torch.nn.functional.pad(slot.offset, (0, 4 * n_control - 6))


def excess(res: Residuals, config: DecoderParams) -> torch.Tensor:
    """How far each hinge's value lies beyond its band (signed; 0 where the hinge is off): (B, M)."""
    lower, upper, _ = _bands_of(res, config)
    return res.values - torch.clamp(res.values, lower, upper)


def active_set(over: torch.Tensor) -> torch.Tensor:
    """Which hinges are on, as 0/1 floats (B, M), from their excess (B, M): the piece of f.

    Floats, not booleans: boolean kernels are slower than float ones on the CPU here.
    """
    return torch.sign(torch.abs(over))


def objective(res: Residuals, config: DecoderParams) -> torch.Tensor:
    """f at the control points res was computed from: shape (B,)."""
    _, _, weight = _bands_of(res, config)
    smooth = torch.sum(res.acc**2, dim=1) + torch.sum(res.jerk**2, dim=1)
    return config.smoothness_weight * smooth + torch.sum(weight * excess(res, config) ** 2, dim=1)


def gradient(
    deviation: torch.Tensor, over: torch.Tensor, slot: Slots, config: DecoderParams, ops: Operators
) -> torch.Tensor:
    """df/dx of the free variables (B, 2F), from the points' deviation from the straight line
    between their ends (B, 2C) and the hinges' excess (B, M). Differentiable in all its inputs
    (this is g(x, theta) of implicit differentiation)."""
    n_slots = slot.offset.shape[1]
    linear = torch.addmm(deviation @ ops.grad_smooth, over[:, n_slots:], ops.grad_limit)
    per_slot = (over[:, :n_slots, None] * slot.direction.unflatten(1, (-1, 2))).flatten(1)
    push = torch.zeros_like(deviation).scatter_add(1, slot.point_index, per_slot)
    return linear - (2.0 * config.collision_weight) * push[:, 2:-2]


def hessian_bands(active: torch.Tensor, slot: Slots, config: DecoderParams, ops: Operators) -> torch.Tensor:
    """The Hessian of f over the free points on the piece ``active`` (B, M), in flattened band
    storage (B, 7 * 2F): the smoothness bands, plus 2 lf/dt^4 a a^T for every active limit hinge
    with difference row a (per axis tri- and pentadiagonal, so bands 0, 2 and 4), plus 2 lc d d^T
    on the point's 2 x 2 block for every active collision slot (bands 0 and 1). Not
    differentiable."""
    batch, n_slots = slot.offset.shape
    bands = ops.smooth_bands.expand(batch, -1).clone()
    per_column = bands.view(batch, -1, BANDS)  # [b, m, r] = H[m + r, m]
    n_free = per_column.shape[1] // 2
    limit_on = active[:, n_slots:]
    if float(limit_on.sum()) > 0:
        weight = 2.0 * limit_weight(config)
        wv = limit_on[:, : 2 * (n_free + 1)].view(batch, n_free + 1, 2)
        wa = torch.nn.functional.pad(limit_on[:, 2 * (n_free + 1) :].view(batch, n_free, 2), (0, 0, 1, 1))
        # Free point i is control point i + 1. D1^T W D1: diagonal w[i] + w[i+1], next point
        # -w[i+1]. D2^T W D2 with wa padded by one row each side (wa[i] is acceleration row i - 1):
        # diagonal w[i-1] + 4 w[i] + w[i+1], next point -2 (w[i] + w[i+1]), the one after w[i+1].
        diagonal = wv[:, :-1] + wv[:, 1:] + wa[:, :-2] + 4.0 * wa[:, 1:-1] + wa[:, 2:]
        next_point = -wv[:, 1:-1] - 2.0 * (wa[:, 1:-2] + wa[:, 2:-1])
        for offset, band in enumerate((diagonal, next_point, wa[:, 2:-2])):
            per_column[:, : 2 * (n_free - offset), 2 * offset] += weight * band.flatten(1)
    if n_slots:
        block = (2.0 * config.collision_weight) * active[:, :n_slots, None] * slot.outer
        bands.scatter_add_(1, slot.band_index, block.flatten(1))
    return bands
