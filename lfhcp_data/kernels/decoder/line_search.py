"""Exact line search for the decoder's objective along a Newton direction.

Along a ray x + alpha * p the objective phi(alpha) is a convex piecewise quadratic in one variable:
each hinge w * max(0, s + alpha * u)^2 switches once, at -s / u, so phi'(alpha) is piecewise linear
and increasing. Its root is found by a safeguarded one-dimensional Newton iteration that starts at
alpha = 1, where a Newton direction ends when no hinge switches on the way. A Newton step is exact
on a linear piece, so once a step lands on the piece it started from it has found the root; a step
that leaves the bracket [low, high] (phi'(low) < 0 <= phi'(high)) is replaced by bisection.

An exact step rather than backtracking matters: the limit hinges weigh lf/dt^4, about 2000, against
the smoothness term's 1, and halving steps would creep towards them one activation at a time. The
search is written in float arithmetic only (masks as 0/1 floats, no sorting and no boolean
``where`` on the large (k, M) arrays, which are slow on the CPU) and so suits any device.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from lfhcp_data.kernels.decoder.objective import Residuals, Slots, hinge_bands, residuals
from lfhcp_data.kernels.decoder.params import DecoderParams

MAX_ROOT_STEPS = 30
"""Cap on the one-dimensional steps; samples still searching then take the bracket's low end."""


class StepLength(NamedTuple):
    """length (k,): the minimiser of phi along the ray (a point of descent if the search was cut
    short), 0 where none was found; full (k,) bool: no hinge switched between 0 and 1, so the step
    was the piece's own Newton step (length 1); valid (k,) bool: the length is finite and positive."""

    length: torch.Tensor
    full: torch.Tensor
    valid: torch.Tensor


def exact_step(
    at: Residuals, active: torch.Tensor, step_pts: torch.Tensor, slot: Slots, config: DecoderParams
) -> StepLength:
    """The exact minimiser of phi(alpha) = f(x + alpha p) over alpha > 0.

    at: ``Residuals`` of x (k samples); active (k, M): its active set (``objective.active_set``);
    step_pts (k, 2C): the direction p as flattened points, zero at the pinned ends; slot: the
    samples' ``Slots``. p must be a descent direction (phi'(0) < 0), as a Newton direction is.
    """
    rate = residuals(step_pts, slot, None)
    ls = config.smoothness_weight
    base_a = 2.0 * ls * (torch.sum(at.acc * rate.acc, dim=1) + torch.sum(at.jerk * rate.jerk, dim=1))
    base_b = 2.0 * ls * (torch.sum(rate.acc**2, dim=1) + torch.sum(rate.jerk**2, dim=1))
    k, n_slots = slot.offset.shape
    lower, upper, weight = hinge_bands(
        n_slots, step_pts.shape[1] // 2, config, step_pts.dtype, step_pts.device
    )
    # Each hinge is w * (excess of s + alpha u beyond [lower, upper])^2.
    s, u = at.values, rate.values  # (k, M)
    first = 2.0 * weight * u  # phi' gains first * excess, phi'' gains second while the excess is not 0
    second = first * u

    def excess(alpha: torch.Tensor) -> torch.Tensor:
        value = torch.addcmul(s, alpha[:, None], u)
        return value - torch.clamp(value, lower, upper)

    def slope_curve(alpha: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        over = excess(alpha)
        state = torch.sign(torch.abs(over))
        slope = base_a + base_b * alpha + torch.sum(first * over, dim=1)
        return slope, base_b + torch.sum(second * state, dim=1), state

    alpha = torch.ones(k, dtype=s.dtype, device=s.device)
    slope, curve, state = slope_curve(alpha)
    full = torch.sum(torch.abs(state - active), dim=1) == 0  # nothing switched on [0, 1]
    low = torch.zeros_like(alpha)
    high = torch.full_like(alpha, torch.inf)
    searching = ~full & (slope != 0)
    for _ in range(MAX_ROOT_STEPS):
        if not bool(searching.any()):
            break
        below = slope < 0
        low = torch.where(searching & below, alpha, low)
        high = torch.where(searching & ~below, alpha, high)
        newton = alpha - slope / curve
        inside = (newton > low) & (newton < high)
        bisect = torch.where(torch.isinf(high), 2.0 * low, 0.5 * (low + high))
        alpha = torch.where(searching, torch.where(inside, newton, bisect), alpha)
        slope, curve, new_state = slope_curve(alpha)
        landed = torch.sum(torch.abs(new_state - state), dim=1) == 0
        searching &= ~((inside & landed) | (slope == 0))
        state = new_state
    length = torch.where(searching, low, alpha)
    valid = torch.isfinite(length) & (length > 0)
    return StepLength(torch.where(valid, length, torch.zeros_like(length)), full, valid)
