"""The public entry point of the decoder d: check the inputs, solve exactly, attach implicit gradients."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch

from lfhcp_data.kernels.bspline import N_CONTROL, basis_matrices
from lfhcp_data.kernels.decoder.implicit import NewtonCorrection
from lfhcp_data.kernels.decoder.newton import minimise
from lfhcp_data.kernels.decoder.objective import (
    Slots,
    apply_rows,
    excess,
    gradient,
    hinge_shift,
    objective,
    operators,
    residuals,
    slots,
)
from lfhcp_data.kernels.decoder.params import DecoderParams
from lfhcp_data.kernels.decoder.terms import obstacle_terms, straight_line

_COMPUTE_DTYPE = torch.float64
"""Every solve runs in float64 whatever the input dtype: the smoothness Hessian of the free points has
a condition number near 1e6 (its lowest mode is a slow bend of the whole plan), so float32 would
lose the 1e-4 m the solution must keep. The work is small and bound by per-call overhead, so
float64 costs about what float32 would; results are cast back to the input dtype."""


@dataclass(frozen=True)
class DecoderResult:
    """A decoded batch, in the dtype and on the device of the reference points.

    control_points (B, 34, 2) m; positions (B, 233, 2) m and velocities (B, 233, 2) m/s, the plan
    sampled from the B-spline basis at 0 ... 4.65 s; objective (B,) the minimised f; iterations (B,)
    int64 Newton steps taken; converged (B,) bool; fallbacks, the number of samples that did not
    converge and were given the obstacle-free solution (the straight line between the pinned ends).
    control_points, positions, velocities and objective carry gradients.
    """

    control_points: torch.Tensor
    positions: torch.Tensor
    velocities: torch.Tensor
    objective: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor
    fallbacks: int


@lru_cache(maxsize=16)
def _basis(knot_dt: float, dtype: torch.dtype, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """The (233, 34) position and velocity basis matrices as tensors, cached per dtype and device."""
    mats = basis_matrices(knot_dt)
    return torch.tensor(mats.position, dtype=dtype, device=device), torch.tensor(
        mats.velocity, dtype=dtype, device=device
    )


def _check_finite(name: str, tensor: torch.Tensor) -> None:
    """Raise ValueError if tensor holds NaN or inf (x - x is 0 exactly for finite x, NaN otherwise;
    one float reduction, far cheaper than a boolean ``isfinite(...).all()`` on the CPU)."""
    if tensor.numel() and not bool(torch.sum(tensor - tensor) == 0):
        raise ValueError(
            f"{name} holds NaN or inf; every input must be finite "
            "(to remove an obstacle set its presence to 0 or move it far away, e.g. 1e6 m)"
        )


def parse_inputs(
    reference_pts: torch.Tensor,
    obstacle_centres: torch.Tensor,
    obstacle_radii: torch.Tensor | float,
    presence: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Check shapes, dtypes, devices and finiteness; return float64 tensors in the solver's shapes.

    reference_pts (B, 34, 2); obstacle_centres (B, N, 2) or (B, N, 34, 2); obstacle_radii (B, N), a
    0-d tensor or a number; presence (B, N, 34). Returns reference_pts (B, 34, 2), the centres as
    given, radii (B, N) and presence (B, N, 34), all float64 and still differentiable. Raises
    ValueError on any mismatch.
    """
    if not isinstance(reference_pts, torch.Tensor):
        raise ValueError("reference_pts must be a torch.Tensor")
    if reference_pts.dtype not in (torch.float32, torch.float64):
        raise ValueError(f"reference_pts must be float32 or float64, got {reference_pts.dtype}")
    if reference_pts.dim() != 3 or reference_pts.shape[1:] != (N_CONTROL, 2):
        raise ValueError(
            f"reference_pts must have shape (B, {N_CONTROL}, 2), got {tuple(reference_pts.shape)}"
        )
    batch = reference_pts.shape[0]
    dtype, device = reference_pts.dtype, reference_pts.device

    for name, tensor in (("obstacle_centres", obstacle_centres), ("presence", presence)):
        if not isinstance(tensor, torch.Tensor):
            raise ValueError(f"{name} must be a torch.Tensor")
        if tensor.dtype != dtype or tensor.device != device:
            raise ValueError(
                f"{name} is {tensor.dtype} on {tensor.device}, reference_pts is {dtype} on {device}; they must match"
            )
    static = obstacle_centres.dim() == 3 and obstacle_centres.shape[2] == 2
    moving = obstacle_centres.dim() == 4 and obstacle_centres.shape[2:] == (N_CONTROL, 2)
    if not (static or moving) or obstacle_centres.shape[0] != batch:
        raise ValueError(
            f"obstacle_centres must have shape (B, N, 2) or (B, N, {N_CONTROL}, 2) with B = {batch}, "
            f"got {tuple(obstacle_centres.shape)}"
        )
    centres = obstacle_centres
    n_obstacles = centres.shape[1]
    if presence.shape != (batch, n_obstacles, N_CONTROL):
        raise ValueError(
            f"presence must have shape (B, N, {N_CONTROL}) = {(batch, n_obstacles, N_CONTROL)}, got {tuple(presence.shape)}"
        )

    if isinstance(obstacle_radii, torch.Tensor):
        if obstacle_radii.dtype != dtype or obstacle_radii.device != device:
            raise ValueError(
                f"obstacle_radii is {obstacle_radii.dtype} on {obstacle_radii.device}, "
                f"reference_pts is {dtype} on {device}; they must match"
            )
        if obstacle_radii.dim() == 0:
            radii = obstacle_radii.expand(batch, n_obstacles)
        elif obstacle_radii.shape == (batch, n_obstacles):
            radii = obstacle_radii
        else:
            raise ValueError(
                f"obstacle_radii must be a scalar or have shape (B, N) = {(batch, n_obstacles)}, "
                f"got {tuple(obstacle_radii.shape)}"
            )
    elif isinstance(obstacle_radii, (int, float)) and not isinstance(obstacle_radii, bool):
        radii = torch.full((batch, n_obstacles), float(obstacle_radii), dtype=dtype, device=device)
    else:
        raise ValueError(
            f"obstacle_radii must be a number or a torch.Tensor, got {type(obstacle_radii).__name__}"
        )

    for name, tensor in (
        ("reference_pts", reference_pts),
        ("obstacle_centres", centres),
        ("obstacle_radii", radii),
        ("presence", presence),
    ):
        _check_finite(name, tensor)
    return (
        reference_pts.to(_COMPUTE_DTYPE),
        centres.to(_COMPUTE_DTYPE),
        radii.to(_COMPUTE_DTYPE),
        presence.to(_COMPUTE_DTYPE),
    )


def solve(
    reference_pts: torch.Tensor,
    obstacle_centres: torch.Tensor,
    obstacle_radii: torch.Tensor | float,
    presence: torch.Tensor,
    config: DecoderParams | None = None,
) -> DecoderResult:
    """Decode a batch of hallucinated obstacles into the plan the Ego-Planner problem gives.

    reference_pts (B, 34, 2) m, robot frame, the first and last pinned as Q[0] and Q[33];
    obstacle_centres (B, N, 2) m, or (B, N, 34, 2) for one centre per reference time;
    obstacle_radii (B, N) m or a scalar; presence (B, N, 34) in [0, 1] (soft masks, one-hot or
    ones). All tensors share one dtype (float32 or float64) and device; the result follows them.

    The minimiser is exact (semi-smooth Newton, float64 throughout) and its gradients with respect
    to all four inputs come from implicit differentiation at the solution. A sample that does not
    converge within ``config.max_iterations`` gets the obstacle-free solution and is flagged.
    """
    cfg = config if config is not None else DecoderParams()
    ref, centres, radii, mask = parse_inputs(reference_pts, obstacle_centres, obstacle_radii, presence)
    out_dtype, device = reference_pts.dtype, reference_pts.device

    slot = slots(obstacle_terms(ref, centres, radii, mask, cfg.clearance), N_CONTROL)
    shift = hinge_shift(slot, N_CONTROL)
    ops = operators(N_CONTROL, cfg, _COMPUTE_DTYPE, device)
    line = straight_line(ref).flatten(1)
    with torch.no_grad():
        constant = Slots(*(t.detach() for t in slot))
        line_values = residuals(line.detach(), constant, shift.detach()).values
        newton = minimise(line_values, constant, cfg, ops)

    needs_grad = torch.is_grad_enabled() and any(t.requires_grad for t in (ref, centres, radii, mask))
    free_pts = (line.detach() + newton.deviation)[:, 2:-2]
    ends = ref.flatten(1)
    if needs_grad:
        at_solution = torch.cat((ends[:, :2], free_pts, ends[:, -2:]), dim=1)
        deviation = at_solution - straight_line(at_solution.unflatten(1, (-1, 2))).flatten(1)
        over = excess(residuals(at_solution, slot, shift), cfg)
        free_pts = free_pts + NewtonCorrection.apply(gradient(deviation, over, slot, cfg, ops), newton.factor)
    solved = torch.cat((ends[:, :2], free_pts, ends[:, -2:]), dim=1)
    flat = torch.where(newton.converged[:, None], solved, line)
    value = objective(residuals(flat, slot, shift), cfg)
    control = flat.unflatten(1, (-1, 2))

    control_out = control.to(out_dtype)
    position_basis, velocity_basis = _basis(cfg.knot_dt, out_dtype, device)
    return DecoderResult(
        control_points=control_out,
        positions=apply_rows(position_basis, control_out),
        velocities=apply_rows(velocity_basis, control_out),
        objective=value.to(out_dtype),
        iterations=newton.iterations,
        converged=newton.converged,
        fallbacks=int((~newton.converged).sum()),
    )
