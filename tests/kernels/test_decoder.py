"""The differentiable decoder d (lfhcp_data.kernels.decoder): exactness, gradients, robustness.

The reference objective below is written here, from docs/method.md section 3 and the public code's
``CVX_Decoder``, independently of the kernel: the kernel's solution must be a stationary point of
it (the objective is convex, so that makes it the minimiser) and must report its value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from lfhcp_data.config.decoder import DecoderConfig
from lfhcp_data.kernels import decoder
from lfhcp_data.kernels.bspline import KNOT_DT, basis_matrices
from lfhcp_data.kernels.decoder import linalg
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.kernels.decoder.params import DecoderParams
from lfhcp_data.testing.decoder_problems import random_problems

C = 34
F64 = torch.float64


def reference_objective(
    control_pts: torch.Tensor,
    reference_pts: torch.Tensor,
    centres: torch.Tensor,
    radii: torch.Tensor,
    presence: torch.Tensor,
    cfg: DecoderParams,
) -> torch.Tensor:
    """f of docs/method.md section 3 for control points (B, 34, 2), straight from its formulas: (B,)."""
    per_point = centres if centres.dim() == 4 else centres[:, :, None].expand(-1, -1, C, -1)
    line = reference_pts[:, :1] + torch.linspace(0, 1, C, dtype=F64)[None, :, None] * (
        reference_pts[:, -1:] - reference_pts[:, :1]
    )
    diff = reference_pts[:, None] - per_point
    direction = diff / torch.linalg.norm(diff, dim=-1, keepdim=True)
    r = radii[:, :, None]
    projection = (torch.sum(per_point * direction, dim=-1) + r) * presence
    on = (torch.linalg.norm(line[:, None] - per_point, dim=-1) <= (r + cfg.clearance) * presence).to(F64)
    hinge = cfg.clearance * on - (torch.sum(control_pts[:, None] * direction, dim=-1) - projection) * on
    vel = torch.diff(control_pts, dim=1)
    acc = torch.diff(control_pts, n=2, dim=1)
    jerk = torch.diff(control_pts, n=3, dim=1)
    v = vel / cfg.knot_dt
    a = acc / cfg.knot_dt**2
    smooth = (acc**2).sum((1, 2)) + (jerk**2).sum((1, 2))
    collision = (torch.relu(hinge) ** 2).sum((1, 2))
    feasible = (torch.relu(v.abs() - cfg.max_velocity) ** 2).sum((1, 2)) / cfg.knot_dt**2 + (
        torch.relu(a.abs() - cfg.max_acceleration) ** 2
    ).sum((1, 2))
    return (
        cfg.smoothness_weight * smooth + cfg.collision_weight * collision + cfg.feasibility_weight * feasible
    )


def stationarity(problem, result, cfg: DecoderParams) -> tuple[torch.Tensor, torch.Tensor]:
    """The reference objective and the largest entry of its gradient over the free points, per sample."""
    q = result.control_points.detach().to(F64).clone().requires_grad_(True)
    args = [t.detach().to(F64) for t in problem]
    value = reference_objective(q, *args, cfg)
    (grad,) = torch.autograd.grad(value.sum(), q)
    return value.detach(), grad[:, 1:-1].abs().flatten(1).amax(dim=1)


def straight(start, end, batch=1) -> torch.Tensor:
    """Reference points on the segment start -> end, equally spaced: (batch, 34, 2)."""
    s = torch.tensor(start, dtype=F64)
    e = torch.tensor(end, dtype=F64)
    return (s + torch.linspace(0, 1, C, dtype=F64)[:, None] * (e - s)).expand(batch, -1, -1).clone()


# ---------------------------------------------------------------------------------------- hand cases


def _closed_form_free_path(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Minimise sum(acc^2 + jerk^2) of 34 points with pinned ends by one linear solve: (34, 2)."""
    eye = np.eye(C)
    d2, d3 = np.diff(eye, 2, axis=0), np.diff(eye, 3, axis=0)
    gram = d2.T @ d2 + d3.T @ d3
    free = np.arange(1, C - 1)
    ends = np.array([0, C - 1])
    pts = np.zeros((C, 2))
    pts[0], pts[-1] = start, end
    pts[free] = np.linalg.solve(gram[np.ix_(free, free)], -gram[np.ix_(free, ends)] @ pts[ends])
    return pts


@pytest.mark.parametrize("end", [(3.0, 1.0), (0.2, -0.1), (30.0, -12.0)])
def test_no_obstacles_gives_the_closed_form_minimum(end):
    """Without obstacles the decoder returns the minimum acc + jerk curve (here the straight line; the
    30 m plan also exceeds vmax everywhere, which leaves that line optimal)."""
    rng = np.random.default_rng(0)
    ref = torch.from_numpy(rng.normal(size=(1, C, 2)) * 0.3)
    ref[0, 0] = torch.tensor([0.1, -0.2])
    ref[0, -1] = torch.tensor(end)
    expected = _closed_form_free_path(ref[0, 0].numpy(), ref[0, -1].numpy())
    np.testing.assert_allclose(expected, np.linspace(ref[0, 0].numpy(), ref[0, -1].numpy(), C), atol=1e-9)
    for centres, presence in (
        (torch.zeros(1, 0, 2, dtype=F64), torch.zeros(1, 0, C, dtype=F64)),
        (torch.zeros(1, 3, 2, dtype=F64), torch.zeros(1, 3, C, dtype=F64)),
    ):
        result = solve(ref, centres, 0.5, presence)
        np.testing.assert_allclose(result.control_points[0].numpy(), expected, atol=1e-9)
        assert result.converged.all() and result.fallbacks == 0


def test_plan_comes_from_the_bspline_basis():
    problem = random_problems(4, 3, "soft", seed=3)
    result = solve(*problem)
    basis = basis_matrices()
    q = result.control_points.numpy()
    assert result.positions.shape == (4, 233, 2) and result.velocities.shape == (4, 233, 2)
    np.testing.assert_allclose(result.positions.numpy(), basis.position @ q, atol=1e-12)
    np.testing.assert_allclose(result.velocities.numpy(), basis.velocity @ q, atol=1e-10)


def _swerve_problem() -> tuple[torch.Tensor, torch.Tensor]:
    """A recorded path that swerved 1 m to the left of an obstacle sitting on the straight line."""
    t = torch.arange(C, dtype=F64)
    ref = torch.stack((0.1 * (t - 1), torch.sin(math.pi * t / (C - 1)) ** 2), dim=-1)[None]
    line = straight(ref[0, 0].tolist(), ref[0, -1].tolist())
    return ref, line[:, C // 2][:, None].clone()


@pytest.mark.parametrize("weight, slack", [(0.1, 0.01), (1e4, 1e-4)])
def test_obstacle_on_the_straight_line_pushes_the_path_clear(weight, slack):
    """Every active control point ends at least the clearance beyond the obstacle's surface along
    d (up to the penalty's slack: 4 mm at the paper's weight, none with a stiff one)."""
    cfg = DecoderParams(collision_weight=weight)
    ref, centre = _swerve_problem()
    result = solve(ref, centre, 0.5, torch.ones(1, 1, C, dtype=F64), cfg)
    assert result.converged.all()
    line = straight(ref[0, 0].tolist(), ref[0, -1].tolist())[0]
    c = centre[0, 0]
    active = torch.linalg.norm(line - c, dim=-1) <= 0.5 + cfg.clearance
    assert active.sum() >= 10
    d = (ref[0] - c) / torch.linalg.norm(ref[0] - c, dim=-1, keepdim=True)
    beyond = torch.sum((result.control_points[0] - c) * d, dim=-1) - 0.5
    assert bool((beyond[active] >= cfg.clearance - slack).all()), beyond[active]
    assert bool((torch.sum((line - c) * d, dim=-1)[active] - 0.5 < cfg.clearance).all())  # the line was not


# ------------------------------------------------------------------------------ exactness, objective


@pytest.mark.parametrize("kind", ["ones", "one_hot", "soft"])
@pytest.mark.parametrize("n_obstacles, moving", [(1, False), (10, False), (10, True), (20, False)])
def test_solution_is_the_minimiser_of_the_reference_objective(kind, n_obstacles, moving):
    cfg = DecoderParams()
    problem = random_problems(32, n_obstacles, kind, moving=moving, seed=11 + n_obstacles)
    result = solve(*problem, cfg)
    assert result.converged.all()
    value, grad = stationarity(problem, result, cfg)
    assert float(grad.max()) < 1e-8
    torch.testing.assert_close(result.objective, value, rtol=1e-10, atol=1e-12)


def test_float32_and_float64_agree():
    problem64 = random_problems(64, 10, "soft", seed=4)
    problem32 = random_problems(64, 10, "soft", seed=4, dtype=torch.float32)
    r64 = solve(*problem64)
    r32 = solve(*problem32)
    for field in ("control_points", "positions", "velocities", "objective"):
        assert getattr(r32, field).dtype == torch.float32
    # Only the rounding of the inputs to float32 separates them.
    assert float((r32.control_points.double() - r64.control_points).abs().max()) < 1e-4
    assert r32.converged.all() and r64.converged.all()


def test_convergence_rate_on_random_problems():
    """Fewer than 0.1 % of samples fall back to the obstacle-free plan."""
    samples = fallbacks = 0
    seed = 100
    for n_obstacles in (1, 10, 20):
        for kind in ("ones", "one_hot", "soft"):
            for moving in (False, True):
                for _ in range(2):
                    problem = random_problems(128, n_obstacles, kind, moving=moving, seed=seed)
                    seed += 1
                    result = solve(*problem)
                    samples += 128
                    fallbacks += result.fallbacks
                    assert result.fallbacks == int((~result.converged).sum())
    assert samples == 4608
    assert fallbacks < 0.001 * samples


def test_fallback_is_the_obstacle_free_plan_and_is_flagged():
    cfg = DecoderParams(max_iterations=1)
    problem = random_problems(16, 10, "ones", seed=2)
    result = solve(*problem, cfg)
    assert result.fallbacks > 0 and result.fallbacks == int((~result.converged).sum())
    ref = problem.reference_pts
    failed = int((~result.converged).nonzero()[0])
    line = ref[failed, :1] + torch.linspace(0, 1, C, dtype=F64)[:, None] * (ref[failed, -1] - ref[failed, 0])
    torch.testing.assert_close(result.control_points[failed], line)


# ---------------------------------------------------------------------------------------- gradients


def _gradcheck_inputs(moving: bool, seed: int):
    problem = random_problems(2, 2, "soft", moving=moving, seed=seed)
    return tuple(t.clone().requires_grad_(True) for t in problem)


#: Central-difference step of the gradient checks. The objective is piecewise quadratic, so away from a
#: hinge's kink central differences have no truncation error and the solver's answer is exact (Newton
#: ends on the active set): what remains is rounding, about kappa * u * |Q| / eps with u = 2.2e-16.
#: Measured on these problems: at most 1.3e-5 at eps 1e-6 (above gradcheck's atol on some CPUs) and
#: 1.3e-6 at eps 1e-5, so eps 1e-5 with atol 1e-5 keeps an 8x margin whatever the CPU's rounding.
GRADCHECK_EPS = 1e-5


@pytest.mark.parametrize("moving, seed", [(False, 21), (True, 54)])
def test_gradcheck_float64(moving, seed):
    inputs = _gradcheck_inputs(moving, seed)
    result = solve(*inputs)
    assert result.converged.all() and int(result.iterations.min()) > 0  # obstacles are active

    def decoded(*args):
        out = solve(*args)
        return out.control_points, out.objective

    assert torch.autograd.gradcheck(decoded, inputs, eps=GRADCHECK_EPS, atol=1e-5, rtol=1e-4)


def test_gradients_of_a_plan_loss_match_central_differences():
    """A training-like loss: squared error of the decoded plan against a target plan."""
    problem = random_problems(3, 10, "soft", seed=8)
    target = torch.randn(3, 233, 2, dtype=F64, generator=torch.Generator().manual_seed(1))

    def loss(*args):
        out = solve(*args)
        return ((out.positions - target) ** 2).sum() + (out.velocities**2).sum() * 0.1

    inputs = [t.clone().requires_grad_(True) for t in problem]
    loss(*inputs).backward()
    for i in (1, 3):  # centres and presence
        grad = inputs[i].grad.reshape(-1)
        for j in torch.argsort(grad.abs(), descending=True)[:6].tolist():
            up = [t.clone() for t in problem]
            down = [t.clone() for t in problem]
            up[i].reshape(-1)[j] += 1e-6
            down[i].reshape(-1)[j] -= 1e-6
            numeric = (loss(*up) - loss(*down)).item() / 2e-6
            assert numeric == pytest.approx(grad[j].item(), rel=1e-4, abs=1e-6)


# --------------------------------------------------------------------------------------- robustness


def _finite(result) -> bool:
    fields = (result.control_points, result.positions, result.velocities, result.objective)
    return all(bool(torch.isfinite(t).all()) for t in fields)


def _finite_grads(inputs) -> bool:
    return all(t.grad is None or bool(torch.isfinite(t.grad).all()) for t in inputs)


def test_centre_exactly_on_a_reference_point():
    """d is undefined there; the safe direction points from the centre to the straight-line point,
    and the control point is pushed clear along it."""
    t = torch.arange(C, dtype=F64)
    ref = torch.stack((0.1 * (t - 1), 0.5 * torch.sin(math.pi * t / (C - 1)) ** 2), dim=-1)[None]
    centres = ref[:, [5, 17, 17]].clone()  # two obstacles on reference point 17, one on 5
    inputs = [ref.clone().requires_grad_(True), centres.requires_grad_(True)]
    presence = torch.ones(1, 3, C, dtype=F64, requires_grad=True)
    result = solve(inputs[0], inputs[1], 0.5, presence)
    assert result.converged.all() and _finite(result)
    (result.positions.sum() + result.objective.sum()).backward()
    assert _finite_grads(inputs + [presence])
    line = straight(ref[0, 0].tolist(), ref[0, -1].tolist())[0]
    c = ref[0, 17]
    assert float(torch.linalg.norm(line[17] - c)) < 0.9  # so the term at point 17 is on
    safe = (line[17] - c) / torch.linalg.norm(line[17] - c)
    beyond = float(torch.dot(result.control_points[0, 17].detach() - c, safe)) - 0.5
    assert beyond > 0.4 - 0.05


def test_centre_on_both_the_reference_point_and_the_straight_line():
    ref = straight((0.0, 0.0), (3.0, 0.0))
    centres = ref[:, 12][:, None].clone()
    result = solve(ref, centres, 0.5, torch.ones(1, 1, C, dtype=F64))
    assert result.converged.all() and _finite(result)
    assert float(result.control_points[0, 12, 1]) > 0.3  # pushed along the fallback +y


def test_zero_length_plans():
    ref = torch.full((3, C, 2), 1.5, dtype=F64)
    centres = torch.tensor([[[1.5, 1.5]], [[1.8, 1.2]], [[9.0, 9.0]]], dtype=F64)
    inputs = [ref.clone().requires_grad_(True), centres.clone().requires_grad_(True)]
    result = solve(inputs[0], inputs[1], 0.5, torch.ones(3, 1, C, dtype=F64))
    assert result.converged.all() and _finite(result)
    result.objective.sum().backward()
    assert _finite_grads(inputs)


def test_absent_and_far_obstacles_change_nothing():
    problem = random_problems(16, 10, "soft", seed=6)
    free = solve(problem.reference_pts, problem.obstacle_centres[:, :0], 0.5, problem.presence[:, :0])
    absent = solve(
        problem.reference_pts,
        problem.obstacle_centres,
        problem.obstacle_radii,
        torch.zeros_like(problem.presence),
    )
    far = solve(
        problem.reference_pts, problem.obstacle_centres + 1e6, problem.obstacle_radii, problem.presence
    )
    for result in (absent, far):
        assert result.converged.all() and _finite(result)
        torch.testing.assert_close(result.control_points, free.control_points, rtol=0, atol=1e-12)
        torch.testing.assert_close(result.objective, free.objective, rtol=0, atol=1e-12)


def test_empty_batch():
    result = solve(torch.zeros(0, C, 2), torch.zeros(0, 4, 2), 0.5, torch.zeros(0, 4, C))
    assert result.control_points.shape == (0, C, 2) and result.fallbacks == 0


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    scale=st.sampled_from([1e-3, 1.0, 30.0, 1e3]),
    n_obstacles=st.integers(0, 6),
    radius=st.floats(0.0, 5.0),
)
def test_any_finite_input_gives_a_finite_converged_plan(seed, scale, n_obstacles, radius):
    gen = torch.Generator().manual_seed(seed)
    ref = torch.cumsum(torch.randn(2, C, 2, generator=gen, dtype=F64), dim=1) * scale
    pick = torch.randint(0, C, (2, n_obstacles), generator=gen)
    centres = torch.gather(ref, 1, pick[..., None].expand(-1, -1, 2))
    centres = centres + torch.randn(centres.shape, generator=gen, dtype=F64) * scale * 0.3
    presence = torch.rand(2, n_obstacles, C, generator=gen, dtype=F64)
    inputs = [ref.requires_grad_(True), centres.requires_grad_(True), presence.requires_grad_(True)]
    result = solve(inputs[0], inputs[1], radius, inputs[2])
    assert _finite(result) and result.converged.all()
    result.positions.sum().backward()
    assert _finite_grads(inputs)


# ----------------------------------------------------------------------------- inputs and settings


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda p: {**p, "reference_pts": p["reference_pts"][:, :10]}, "reference_pts"),
        (lambda p: {**p, "obstacle_centres": p["obstacle_centres"][:, :, :1]}, "obstacle_centres"),
        (lambda p: {**p, "presence": p["presence"][:, :, :5]}, "presence"),
        (lambda p: {**p, "obstacle_radii": p["obstacle_radii"][:, :1]}, "obstacle_radii"),
        (lambda p: {**p, "presence": p["presence"].float()}, "presence"),
        (lambda p: {**p, "obstacle_radii": "0.5"}, "obstacle_radii"),
        (lambda p: {**p, "reference_pts": p["reference_pts"].long()}, "float32 or float64"),
        (lambda p: {**p, "obstacle_centres": p["obstacle_centres"] * float("nan")}, "NaN or inf"),
        (lambda p: {**p, "presence": p["presence"] + float("inf")}, "NaN or inf"),
    ],
    ids=[
        "short-reference",
        "centre-shape",
        "presence-shape",
        "radii-shape",
        "presence-dtype",
        "radius-string",
        "integer-reference",
        "nan-centres",
        "inf-presence",
    ],
)
def test_bad_inputs_raise_value_error(change, message):
    problem = random_problems(2, 3, "soft", seed=0)._asdict()
    with pytest.raises(ValueError, match=message):
        solve(**change(problem))


def test_radius_as_scalar_tensor_and_number_agree():
    problem = random_problems(4, 3, "one_hot", seed=9)
    as_number = solve(problem.reference_pts, problem.obstacle_centres, 0.5, problem.presence)
    as_tensor = solve(
        problem.reference_pts, problem.obstacle_centres, torch.tensor(0.5, dtype=F64), problem.presence
    )
    per_obstacle = solve(
        problem.reference_pts, problem.obstacle_centres, torch.full((4, 3), 0.5, dtype=F64), problem.presence
    )
    torch.testing.assert_close(as_number.control_points, as_tensor.control_points)
    torch.testing.assert_close(as_number.control_points, per_obstacle.control_points)


def test_config_defaults_and_validation():
    cfg = DecoderConfig()
    assert (cfg.smoothness_weight, cfg.collision_weight, cfg.feasibility_weight) == (1.0, 0.1, 1.0)
    assert (cfg.max_velocity, cfg.max_acceleration, cfg.clearance, cfg.knot_dt) == (2.0, 10.0, 0.4, 0.15)
    for bad in (
        {"smoothness_weight": 0.0},
        {"collision_weight": -1.0},
        {"knot_dt": 0.0},
        {"max_iterations": 0},
    ):
        with pytest.raises(ValidationError):
            DecoderConfig(**bad)
    with pytest.raises(ValidationError):
        DecoderConfig(colision_weight=0.1)  # a typo is an error
    with pytest.raises(ValidationError):
        cfg.clearance = 0.5  # frozen
    assert cfg.params() == DecoderParams()  # the configuration's defaults are the kernel's
    assert DecoderConfig(collision_weight=0.3, max_iterations=7).params() == DecoderParams(
        collision_weight=0.3, max_iterations=7
    )


def test_knot_dt_is_pinned_to_the_windowing_spacing():
    assert DecoderConfig().knot_dt == KNOT_DT
    for other in (0.1, 0.3, 1):
        with pytest.raises(ValidationError, match="knot_dt is fixed at 0.15 s"):
            DecoderConfig(knot_dt=other)


def test_dense_factorisation_path_matches_the_band_path(monkeypatch):
    """The dense Cholesky path (used off the CPU) gives the same solution and gradients."""
    problem = random_problems(8, 10, "soft", seed=12)
    inputs = [t.clone().requires_grad_(True) for t in problem]
    band = solve(*inputs)
    band.positions.sum().backward()
    band_grads = [t.grad.clone() for t in inputs]
    monkeypatch.setattr(linalg, "uses_dense", lambda device: True)
    decoder.objective.operators.cache_clear()
    try:
        inputs = [t.clone().requires_grad_(True) for t in problem]
        dense = solve(*inputs)
        dense.positions.sum().backward()
    finally:
        decoder.objective.operators.cache_clear()
    torch.testing.assert_close(dense.control_points, band.control_points, rtol=0, atol=1e-10)
    for got, want in zip((t.grad for t in inputs), band_grads):
        torch.testing.assert_close(got, want, rtol=1e-8, atol=1e-10)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_matches_cpu():
    problem = random_problems(16, 10, "soft", seed=13)
    cpu = solve(*problem)
    gpu = solve(*(t.cuda() for t in problem))
    assert gpu.control_points.device.type == "cuda"
    torch.testing.assert_close(gpu.control_points.cpu(), cpu.control_points, rtol=0, atol=1e-9)
