"""The decoder against the public code's cvxpylayers formulation (lfhcp_data.testing.peers.cvxpy_decoder).

208 random problems across N = 1, 10 and 20 obstacles, soft, one-hot and all-ones presence,
static and moving obstacles; the generator places obstacles near, far from and overlapping the
path. The oracle solves the cone program with Clarabel at 1e-12 and differentiates it with
diffcp's LPGD (``ORACLE_SOLVER_ARGS`` explains why not SCS); a smaller check runs the public code's
SCS, tightened to eps 1e-9, forward only.
"""

from __future__ import annotations

import pytest
import torch

pytest.importorskip(
    "cvxpylayers", reason="the oracle needs cvxpy and cvxpylayers: pip install 'lfhcp-data[oracle]'"
)

from lfhcp_data.kernels.bspline import basis_matrices
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.testing.decoder_problems import random_problems
from lfhcp_data.testing.peers.cvxpy_decoder import SCS_TIGHT_SOLVER_ARGS, CvxpyDecoder, public_code_terms

pytestmark = [pytest.mark.integration, pytest.mark.filterwarnings("ignore::DeprecationWarning")]

CASES = [
    # (N, presence, moving, batch, seed)
    (1, "soft", False, 24, 1),
    (1, "one_hot", False, 24, 2),
    (1, "ones", True, 16, 3),
    (10, "soft", False, 24, 4),
    (10, "one_hot", False, 24, 5),
    (10, "soft", True, 16, 6),
    (10, "ones", False, 16, 7),
    (20, "soft", False, 24, 8),
    (20, "one_hot", False, 24, 9),
    (20, "one_hot", True, 16, 10),
]
F64 = torch.float64


def _plan(control_pts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    basis = basis_matrices()
    position = torch.as_tensor(basis.position.copy(), dtype=F64)
    velocity = torch.as_tensor(basis.velocity.copy(), dtype=F64)
    return position @ control_pts, velocity @ control_pts


def _loss(control_pts: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """A reconstruction loss of the decoded plan, per sample: (B,)."""
    positions, velocities = _plan(control_pts)
    return ((positions - target) ** 2).sum((1, 2)) + 0.1 * (velocities**2).sum((1, 2))


@pytest.fixture(scope="module")
def layers() -> dict[int, CvxpyDecoder]:
    return {n: CvxpyDecoder(n) for n in sorted({case[0] for case in CASES})}


def test_cases_cover_at_least_200_problems():
    assert sum(case[3] for case in CASES) >= 200


@pytest.mark.parametrize("n_obstacles, presence, moving, batch, seed", CASES)
def test_control_points_and_gradients_match_the_oracle(layers, n_obstacles, presence, moving, batch, seed):
    problem = random_problems(batch, n_obstacles, presence, moving=moving, seed=seed)
    target = torch.randn(batch, 233, 2, dtype=F64, generator=torch.Generator().manual_seed(seed)) * 0.3

    ours_in = [t.clone().requires_grad_(True) for t in problem]
    ours = solve(*ours_in)
    (plan_grad,) = torch.autograd.grad(
        _loss(ours.control_points, target).sum(), ours.control_points, retain_graph=True
    )
    _loss(ours.control_points, target).sum().backward()
    oracle_in = [t.clone().requires_grad_(True) for t in problem]
    reference = layers[n_obstacles](*oracle_in)
    _loss(reference, target).sum().backward()

    assert ours.converged.all()
    gap = (ours.control_points.detach() - reference.detach()).abs().amax(dim=(1, 2))
    assert float(gap.max()) < 1e-4, f"control points differ by up to {float(gap.max()):.2e} m"

    for name, index in (("centres", 1), ("presence", 3)):
        mine = ours_in[index].grad.flatten(1)
        theirs = oracle_in[index].grad.flatten(1)
        # Relative to the oracle's gradient, with a floor of 1 % of the loss's gradient in the control
        # points for samples whose true gradient is 0 (an obstacle active only at a pinned end),
        # where the oracle returns its noise, about 1e-8 of that.
        floor = 1e-2 * torch.linalg.norm(plan_grad.flatten(1), dim=1)
        scale = torch.maximum(torch.linalg.norm(theirs, dim=1), floor)
        relative = torch.linalg.norm(mine - theirs, dim=1) / scale
        assert float(relative.max()) < 1e-3, (
            f"{name} gradients differ by {float(relative.max()):.2e} relative"
        )


@pytest.mark.parametrize("n_obstacles, presence, seed", [(10, "soft", 40), (10, "one_hot", 41)])
def test_control_points_match_the_public_codes_solver_tightened(n_obstacles, presence, seed):
    problem = random_problems(12, n_obstacles, presence, seed=seed)
    with torch.no_grad():
        ours = solve(*problem).control_points
        scs = CvxpyDecoder(n_obstacles, solver_args=SCS_TIGHT_SOLVER_ARGS)(*problem)
    assert float((ours - scs).abs().max()) < 1e-4


def test_oracle_terms_match_the_public_code_activation():
    """The oracle's terms switch on exactly where the straight line is within (r + clr) m of a centre."""
    problem = random_problems(8, 10, "soft", seed=30)
    direction, projection, clearance = public_code_terms(*problem, clearance=0.4)
    ref = problem.reference_pts
    line = ref[:, :1] + torch.linspace(0, 1, 34, dtype=F64)[None, :, None] * (ref[:, -1:] - ref[:, :1])
    distance = torch.linalg.norm(line[:, None] - problem.obstacle_centres[:, :, None], dim=-1)
    on = distance <= (problem.obstacle_radii[:, :, None] + 0.4) * problem.presence
    assert torch.equal(clearance > 0, on)
    assert torch.equal(direction.abs().sum(-1) > 0, on)
    assert bool((projection[~on] == 0).all())
