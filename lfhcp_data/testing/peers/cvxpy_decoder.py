"""The public code's decoder d as a cvxpylayers problem: the oracle of our tests, the peer of our benchmark.

This is the formulation of ``CVX_Decoder`` in the authors' ``LfH/solver.py``, rebuilt from its
mathematics (docs/method.md section 3): control points Q (34 x 2) with Q[0] and Q[33] pinned to the first
and last reference points, minimising

    ls * (sum acc^2 + sum jerk^2)
  + lc * sum_j sum_i max(0, clr_ij - (<Q_i, d_ij> - p_ij))^2
  + lf * (sum max(0, |v| - vmax)^2 / dt^2 + sum max(0, |a| - amax)^2)

as one cvxpy problem handed to diffcp, which solves the cone program and differentiates it. The
public code runs SCS (``PUBLIC_CODE_SOLVER_ARGS``, what the benchmark times); the oracle of the
tests runs Clarabel at 1e-12 with LPGD derivatives (``ORACLE_SOLVER_ARGS`` says why). The obstacle
terms d, p and clr are computed here exactly as the public code computes them (its ``EPS`` clamps
included), independently of ``lfhcp_data.kernels.decoder``, so that a test comparing the two checks
the term construction as well as the solver.

cvxpy and cvxpylayers are optional dependencies (the ``oracle`` extra): importing this module
without them raises an ImportError that names the extra.
"""

from __future__ import annotations

from typing import Any

import torch

try:
    import cvxpy as cp
    from cvxpylayers.torch import CvxpyLayer
except ImportError as exc:  # pragma: no cover - exercised only where the extra is absent
    raise ImportError(
        "lfhcp_data.testing.peers.cvxpy_decoder needs cvxpy and cvxpylayers: pip install 'lfhcp-data[oracle]'"
    ) from exc

from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.kernels.decoder.params import DecoderParams

EPS = 1e-6
"""The public code's clamp on norms and inverse radii (``solver.EPS``)."""

PUBLIC_CODE_SOLVER_ARGS: dict[str, Any] = {"solve_method": "SCS", "max_iters": 10_000}
"""What ``CVX_Decoder.forward`` passes (``max_iters``), with SCS named explicitly: the diffcp of the
public code defaulted to SCS, today's defaults to ECOS. SCS at its default tolerance (1e-4) and
diffcp's default ``lsqr`` derivative; the benchmark times the peer with these. On these problems
they leave the control points visibly off the exact minimiser (the objective mixes weights from 0.1
to 2000): ``benchmarks/decoder.py`` prints the gap to ours and to the oracle."""

ORACLE_SOLVER_ARGS: dict[str, Any] = {
    "solve_method": "Clarabel",
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
    "max_iter": 500,
    "mode": "lpgd",
    "derivative_kwargs": {"tau": 1e-6, "rho": 0.0},
}
"""The oracle's settings: the interior-point solver Clarabel at 1e-12 (through diffcp, on the same
cone program SCS gets) and diffcp's LPGD derivative (central perturbed re-solves, tau 1e-6).

Why not SCS, which the public code uses: one-off observations from development, with no script
kept. At eps 1e-9 SCS's control points agree with ours (``SCS_TIGHT_SOLVER_ARGS``; the oracle
test checks them to 1e-4 m), but no SCS setting gave gradients to 1e-3 on every sample: diffcp's
default ``lsqr`` derivative was far off on these problems, its exact ``dense`` mode was very slow,
and LPGD needs perturbations below the 1e-6 m by which an active velocity limit is exceeded (the
limit is a stiff penalty), which SCS's accuracy did not support even at eps 1e-11, where it was
slow too. Clarabel solves to 1e-12 in a few dozen iterations, so LPGD at tau 1e-6 tracks the
exact derivative closely (the oracle test checks gradients to 1e-3 relative).
LPGD perturbs the problem by tau times the incoming gradient, so ``CvxpyDecoder`` hands it that
gradient scaled to a largest entry of 1 per sample (and scales the result back): the perturbation
stays near 1e-6 m whatever the loss."""

SCS_TIGHT_SOLVER_ARGS: dict[str, Any] = {
    "solve_method": "SCS",
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "max_iters": 100_000,
}
"""SCS, as the public code runs it but at eps 1e-9 and ten times its iteration cap: for
forward-only comparisons with the public code's own solver."""


def public_code_terms(
    reference_pts: torch.Tensor,
    obstacle_centres: torch.Tensor,
    obstacle_radii: torch.Tensor | float,
    presence: torch.Tensor,
    clearance: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The obstacle terms as ``CVX_Decoder.forward`` builds them, for circles of the given radii.

    reference_pts (B, C, 2); obstacle_centres (B, N, 2) or (B, N, C, 2); obstacle_radii (B, N) or a
    scalar (m); presence (B, N, C) in [0, 1]. Returns the direction d (B, N, C, 2), the projection p
    (B, N, C) and the clearance clr (B, N, C), all zero where the straight-line initial guess is
    farther than (radius + clearance) * presence from the obstacle. Differentiable in every input
    except through the activation test, as in the public code.
    """
    batch, n_control, _ = reference_pts.shape
    centres = obstacle_centres if obstacle_centres.dim() == 4 else obstacle_centres[:, :, None]
    radii = torch.as_tensor(obstacle_radii, dtype=reference_pts.dtype, device=reference_pts.device)
    size = radii.expand(batch, centres.shape[1])[:, :, None, None].expand(-1, -1, 1, 2)

    diff = reference_pts[:, None] - centres
    direction = diff / torch.clamp(torch.linalg.norm(diff, dim=-1, keepdim=True), min=EPS)
    radius_along = 1.0 / torch.clamp(torch.sqrt(torch.sum(direction**2 / size**2, dim=-1)), min=EPS)
    projection = (torch.sum(centres * direction, dim=-1) + radius_along) * presence

    fraction = torch.linspace(0.0, 1.0, n_control, dtype=reference_pts.dtype, device=reference_pts.device)
    straight = reference_pts[:, None, 0] + fraction[None, :, None] * (
        reference_pts[:, None, -1] - reference_pts[:, None, 0]
    )
    dist = straight[:, None] - centres
    dist_len = torch.linalg.norm(dist, dim=-1)
    dist_dir = dist / torch.clamp(dist_len[..., None], min=EPS)
    radius_dist = 1.0 / torch.clamp(torch.sqrt(torch.sum(dist_dir**2 / size**2, dim=-1)), min=EPS)
    in_collision = (dist_len <= (radius_dist + clearance) * presence).to(reference_pts.dtype)

    return direction * in_collision[..., None], projection * in_collision, clearance * in_collision


class _Scale:
    """Per-sample gradient scales (B,), set by ``_Normalise`` and read by ``_Restore`` in one backward."""

    value: torch.Tensor | None = None


class _Normalise(torch.autograd.Function):
    """Identity forward; backward scales each sample's incoming gradient to a largest entry of 1."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, scale: _Scale) -> torch.Tensor:
        ctx.scale = scale
        return x.view_as(x)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        per_sample = grad.abs().flatten(1).amax(dim=1).clamp(min=1e-300)
        ctx.scale.value = per_sample
        return grad / per_sample.reshape(-1, *([1] * (grad.dim() - 1))), None


class _Restore(torch.autograd.Function):
    """Identity forward; backward multiplies each sample's gradient by the scale ``_Normalise`` removed."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, scale: _Scale) -> torch.Tensor:
        ctx.scale = scale
        return x.view_as(x)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        per_sample = ctx.scale.value
        if per_sample is None:
            return grad, None
        return grad * per_sample.reshape(-1, *([1] * (grad.dim() - 1))), None


class CvxpyDecoder:
    """The decoder problem for ``n_obstacles`` obstacles as a ``CvxpyLayer`` (one layer per N).

    Call it like ``lfhcp_data.kernels.decoder.solve``; it returns only the control points, in
    float64, differentiable through diffcp. Gradients of one call must come from one backward pass
    (the gradient scaling described at ``ORACLE_SOLVER_ARGS`` is kept per call).
    """

    def __init__(
        self,
        n_obstacles: int,
        config: DecoderParams | None = None,
        solver_args: dict[str, Any] | None = None,
    ) -> None:
        if n_obstacles < 1:
            raise ValueError(f"n_obstacles must be at least 1, got {n_obstacles}")
        self.config = config if config is not None else DecoderParams()
        self.n_obstacles = n_obstacles
        self.solver_args = dict(ORACLE_SOLVER_ARGS if solver_args is None else solver_args)
        cfg = self.config

        control_pts = cp.Variable((N_CONTROL, 2))
        direction = [cp.Parameter((N_CONTROL, 2)) for _ in range(n_obstacles)]
        projection = [cp.Parameter(N_CONTROL) for _ in range(n_obstacles)]
        clearance = [cp.Parameter(N_CONTROL) for _ in range(n_obstacles)]
        reference_pts = cp.Parameter((N_CONTROL, 2))
        constraints = [control_pts[0] == reference_pts[0], control_pts[-1] == reference_pts[-1]]

        vel = control_pts[1:] - control_pts[:-1]
        acc = vel[1:] - vel[:-1]
        jerk = acc[1:] - acc[:-1]
        smoothness = cp.sum(acc**2) + cp.sum(jerk**2)
        collision = 0
        for d, p, clr in zip(direction, projection, clearance):
            dist = cp.sum(cp.multiply(control_pts, d), axis=1) - p
            collision += cp.sum(cp.maximum(0, clr - dist) ** 2)
        speed = cp.abs(vel / cfg.knot_dt)
        accel = cp.abs(acc / cfg.knot_dt**2)
        feasibility = cp.sum(cp.maximum(0, speed - cfg.max_velocity) ** 2) / cfg.knot_dt**2 + cp.sum(
            cp.maximum(0, accel - cfg.max_acceleration) ** 2
        )
        objective = (
            cfg.smoothness_weight * smoothness
            + cfg.collision_weight * collision
            + cfg.feasibility_weight * feasibility
        )
        problem = cp.Problem(cp.Minimize(objective), constraints)
        if not problem.is_dpp():
            raise RuntimeError("the decoder problem is not DPP; cvxpylayers cannot differentiate it")
        self._layer = CvxpyLayer(
            problem, parameters=direction + projection + clearance + [reference_pts], variables=[control_pts]
        )

    def __call__(
        self,
        reference_pts: torch.Tensor,
        obstacle_centres: torch.Tensor,
        obstacle_radii: torch.Tensor | float,
        presence: torch.Tensor,
    ) -> torch.Tensor:
        """Solve a batch: reference_pts (B, 34, 2), centres (B, N, 2) or (B, N, 34, 2), radii (B, N) or
        a scalar, presence (B, N, 34). Returns the control points (B, 34, 2), float64."""
        if reference_pts.dim() != 3 or reference_pts.shape[1:] != (N_CONTROL, 2):
            raise ValueError(f"reference_pts must be (B, {N_CONTROL}, 2), got {tuple(reference_pts.shape)}")
        if obstacle_centres.shape[1] != self.n_obstacles:
            raise ValueError(
                f"this layer was built for {self.n_obstacles} obstacles, got {obstacle_centres.shape[1]}"
            )
        dtype = torch.float64
        scale = _Scale()
        ref = _Restore.apply(reference_pts.to(dtype), scale)
        centres = _Restore.apply(obstacle_centres.to(dtype), scale)
        mask = _Restore.apply(presence.to(dtype), scale)
        radii: torch.Tensor | float = obstacle_radii
        if isinstance(obstacle_radii, torch.Tensor):
            radii = obstacle_radii.to(dtype)
            if radii.dim() == 2:
                radii = _Restore.apply(radii, scale)
        direction, projection, clearance = public_code_terms(ref, centres, radii, mask, self.config.clearance)
        params = (
            list(torch.unbind(direction, dim=1))
            + list(torch.unbind(projection, dim=1))
            + list(torch.unbind(clearance, dim=1))
            + [ref]
        )
        needs_grad = torch.is_grad_enabled() and any(p.requires_grad for p in params)
        args = self.solver_args
        if not needs_grad:  # diffcp's solve-only path hands every argument to the solver itself
            args = {k: v for k, v in args.items() if k not in ("mode", "derivative_kwargs")}
        (control_pts,) = self._layer(*params, solver_args=args)
        return _Normalise.apply(control_pts, scale)
