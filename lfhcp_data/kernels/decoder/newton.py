"""Batched semi-smooth Newton: the exact minimiser of the decoder's objective.

f is convex, piecewise quadratic, and strongly convex in the free control points (the smoothness
term alone is positive definite once both ends are pinned). A full Newton step on the Hessian of
the current piece lands on the minimiser of that piece's quadratic; if the piece it lands in is the
piece it was computed on, that point is the exact minimiser of f. That is the convergence test,
so the solution is exact up to the rounding of one band Cholesky solve.

The first ``config.undamped_steps`` steps of a sample are full steps: they switch every newly
violated hinge on at once, which finds a chain of saturated velocity limits in a few steps where
a damped step would add one link per step. Full steps alone can cycle between pieces, so after
them every step is followed by the exact line search of ``line_search``, which makes each step a
descent step and the iteration convergent. Samples leave the working set as they converge; a
piece with no active hinge uses the constant factor of the smoothness Hessian.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from lfhcp_data.kernels.decoder import linalg
from lfhcp_data.kernels.decoder.line_search import exact_step
from lfhcp_data.kernels.decoder.objective import (
    Operators,
    Slots,
    active_set,
    excess,
    gradient,
    hessian_bands,
    residuals,
    select,
)
from lfhcp_data.kernels.decoder.params import DecoderParams


class NewtonResult(NamedTuple):
    """The iteration's outcome for a batch (no autograd graph), F = C - 2 free control points.

    deviation (B, 2C): the minimiser's flattened points less the straight line between the pinned
    ends (0 where not converged); factor: the Cholesky factor of the Hessian of the minimiser's
    piece (``linalg``: (B, 14F) bands on the CPU, (B, 2F, 2F) elsewhere), the smoothness factor
    where not converged; iterations (B,) int64: Newton steps taken; converged (B,) bool.
    """

    deviation: torch.Tensor
    factor: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor


def _factors(
    active: torch.Tensor, slot: Slots, config: DecoderParams, ops: Operators
) -> tuple[torch.Tensor, torch.Tensor]:
    """The factor of each sample's piece: the smoothness factor where no hinge is active, a fresh
    factorisation elsewhere. active (k, M) 0/1 floats; slot of the k samples. Returns the factors
    and ok (k,), False where a factorisation failed."""
    k = active.shape[0]
    build = (active.sum(dim=1) > 0).nonzero().squeeze(1)
    if build.numel() == k:
        return linalg.factorize(hessian_bands(active, slot, config, ops))
    factor = ops.smooth_factor.expand(k, *ops.smooth_factor.shape[1:]).clone()
    ok = torch.ones(k, dtype=torch.bool, device=active.device)
    if build.numel():
        fresh, fresh_ok = linalg.factorize(
            hessian_bands(active.index_select(0, build), select(slot, build), config, ops)
        )
        factor.index_copy_(0, build, fresh)
        ok.index_copy_(0, build, fresh_ok)
    return factor, ok


def minimise(line_values: torch.Tensor, slot: Slots, config: DecoderParams, ops: Operators) -> NewtonResult:
    """Minimise f for every sample, starting from the straight line between the pinned ends.

    The iterate is the deviation from that line (zero at the ends). line_values (B, M): the hinge
    values of the straight line (``objective.residuals`` of it with ``hinge_shift``), float64;
    slot: ``Slots`` of the batch, used as constants. Returns a ``NewtonResult``.
    """
    batch = line_values.shape[0]
    device = line_values.device
    n_points = ops.smooth_bands.shape[0] // linalg.BANDS + 4  # 2F free variables and the pinned ends
    out_pts = torch.zeros(batch, n_points, dtype=line_values.dtype, device=device)
    out_factor = ops.smooth_factor.expand(batch, *ops.smooth_factor.shape[1:]).clone()
    iterations = torch.zeros(batch, dtype=torch.int64, device=device)
    converged = torch.zeros(batch, dtype=torch.bool, device=device)

    # The working set: samples still iterating, with their iterate, and the piece and kind of the
    # step that produced it.
    index = torch.arange(batch, device=device)
    pts, w_shift, w_slot = out_pts.clone(), line_values, slot
    piece: torch.Tensor | None = None
    full = torch.zeros(batch, dtype=torch.bool, device=device)
    for step_number in range(config.max_iterations + 1):
        k = index.numel()
        if k == 0:
            break
        res = residuals(pts, w_slot, w_shift)
        over = excess(res, config)
        active = active_set(over)
        # pts is the minimiser of ``piece`` after a full step; if it lies in that piece it is the
        # minimiser of f, and the factor last stored for it is that piece's.
        settled = full & (torch.sum(torch.abs(active - piece), dim=1) == 0) if piece is not None else full
        last = step_number == config.max_iterations or bool(settled.all())
        if last:
            done = settled
        else:
            grad = gradient(pts, over, w_slot, config, ops)
            factor, ok = _factors(active, w_slot, config, ops)
            step = -linalg.solve(factor, grad)
            size = step.abs().amax(dim=1)
            finite = ok & torch.isfinite(size)
            tiny = finite & (size <= config.step_tolerance)  # already at the minimiser of its piece
            # (a settled sample's piece is unchanged, so its new factor equals the stored one)
            out_factor.index_copy_(0, index, factor)
            done = settled | tiny
        finished = done.nonzero().squeeze(1)
        if finished.numel():
            at = index.index_select(0, finished)
            out_pts.index_copy_(0, at, pts.index_select(0, finished))
            converged.index_fill_(0, at, True)
        if last:
            break

        step_pts = torch.nn.functional.pad(step, (2, 2))
        moving = finite & ~done
        if step_number < config.undamped_steps:
            length = torch.ones(k, dtype=pts.dtype, device=device)
            full = moving
        else:
            length, full, valid = exact_step(res, active, step_pts, w_slot, config)
            moving &= valid
        keep = moving.nonzero().squeeze(1)
        index = index.index_select(0, keep)
        iterations.index_add_(0, index, torch.ones_like(index))
        pts = torch.addcmul(pts, length[:, None], step_pts).index_select(0, keep)
        w_shift = w_shift.index_select(0, keep)
        w_slot = select(w_slot, keep)
        piece = active.index_select(0, keep)
        full = full.index_select(0, keep)

    failed = (~converged).nonzero().squeeze(1)
    if failed.numel():
        out_factor.index_copy_(
            0, failed, ops.smooth_factor.expand(failed.numel(), *ops.smooth_factor.shape[1:])
        )
    return NewtonResult(out_pts, out_factor, iterations, converged)
