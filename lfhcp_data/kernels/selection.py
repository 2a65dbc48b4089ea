"""Greedy forward selection of critical points and the acceptance rules (docs/method.md section 5).

Per window, given N sampled obstacles (centre and critical time t_crit each, present only at
t_crit, i.e. a one-hot mask): round r decodes the plan once for every obstacle not chosen yet,
with the r already chosen also present and the rest removed, and adds the one giving the lowest
reconstruction loss. Selection stops when the best candidate lowers the previous loss (the
obstacle-free baseline before round 0) by less than ``min_improvement`` of it (or by no more
than float64 rounding, ``ROUNDING``), or after ``max_obstacles`` rounds. All windows advance
together: a round is one decoder batch of (windows still selecting) x (their remaining
candidates) problems.

Then, in the public code's order (``LfH/eval.py``: ``feature_selection``, then
``reference_collision_checker`` on the chosen obstacles, then ``filter_trajectories``), a window
is rejected

1. ``no_useful_obstacle``: no obstacle passed round 0;
2. ``too_close_at_t_crit``: a chosen obstacle's centre lies within radius + ``t_crit_clearance``
   of the reference point at its own t_crit (public: radius + 0.5 x 0.4 m);
3. ``loss_ratio``: its ratio is above ``max_loss_ratio``, unless the public code's absolute rule
   is on (``absolute_loss_keep``) and the final loss is at most that.

The paper's reading is the default; two rules of the public code are options:

- ``keep_first_obstacle``: round 0 always adds its best obstacle, even one that makes the loss
  worse; the ``min_improvement`` test starts at round 1 (``eval.py:76-84``: ``if round > 0``).
  Off, round 0 must beat the obstacle-free baseline by ``min_improvement`` like every round.
- ``loss_ratio``: "paper" divides the final loss (positions and velocities, the training loss) by
  the loss of the decoder's obstacle-free plan. "public" divides the positions-only loss (squared
  position errors summed over the 233 steps, averaged over x and y; ``eval.py:74``) by the
  squared distance of the plan to the chord from its first to its last position at uniform
  speed, summed over steps and over x and y (``eval.py:122-127``); ``eval.py:130`` drops a window
  above 0.1. The chord is close to the decoder's obstacle-free plan, so the public rule is about
  the paper's on positions alone at twice the threshold, blind to velocities.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.kernels.decoder.params import DecoderParams
from lfhcp_data.kernels.selection_rules import (
    ACCEPTED,
    LOSS_RATIO,
    NO_USEFUL_OBSTACLE,
    TOO_CLOSE,
    SelectionRules,
)

ROUNDING = 1e-12
"""A round must gain more than this share of the window's baseline loss: smaller gains are float64
rounding of an already exact reconstruction, not an improvement."""


def reconstruction_error(
    plan_pos: torch.Tensor, plan_vel: torch.Tensor, positions: torch.Tensor, velocities: torch.Tensor
) -> torch.Tensor:
    """The public code's reconstruction loss of each plan: (B,).

    plan_pos, positions (B, 233, 2) m; plan_vel, velocities (B, 233, 2) m/s. Squared errors of
    positions and velocities summed over the 233 steps, then averaged over the two axes (the
    public code's ``sum(dim=(1, 2)).mean()`` over (B, 2, T, 2)).
    """
    squared = ((plan_pos - positions) ** 2).sum(dim=1) + ((plan_vel - velocities) ** 2).sum(dim=1)
    return squared.mean(dim=-1)


def position_error(plan_pos: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
    """The public code's positions-only loss of each plan (B,) (``LfH/eval.py:74``).

    plan_pos, positions (B, T, 2) m: squared position errors summed over the T steps, averaged over
    the two axes (m^2).
    """
    return ((plan_pos - positions) ** 2).sum(dim=1).mean(dim=-1)


def chord_error(plan_pos: torch.Tensor) -> torch.Tensor:
    """The public code's straight-line loss of each plan (B,) (``LfH/eval.py:122-127``).

    plan_pos (B, T, 2) m. The chord from the first to the last position, traversed at uniform speed
    over the T steps (``linspace(0, 1, T)``), against the plan: squared distances summed over the
    steps and over x and y (m^2).
    """
    fraction = torch.linspace(0, 1, plan_pos.shape[1], dtype=plan_pos.dtype, device=plan_pos.device)[
        None, :, None
    ]
    chord = plan_pos[:, :1] + fraction * (plan_pos[:, -1:] - plan_pos[:, :1])
    return ((chord - plan_pos) ** 2).sum(dim=(1, 2))


@dataclass(frozen=True)
class Selection:
    """The outcome for W windows, M = min(max_obstacles, N) rounds at most.

    order (W, M) int64: indices (0 ... N-1) of the chosen obstacles in the order chosen, -1 after
    the last; loss_after (W, M) float64: the loss once that obstacle was added, NaN after the last;
    n_selected (W,) int64; baseline_loss, final_loss (W,) float64: the training loss of the
    obstacle-free decoded plan and with the chosen obstacles; ratio (W,) float64: the ratio the
    ``loss_ratio`` rule tests (NaN where numerator and denominator are both 0); reason (W,) int64
    into ``REASONS``; fallbacks: decoder samples that did not converge (given the straight line).
    """

    order: torch.Tensor
    loss_after: torch.Tensor
    n_selected: torch.Tensor
    baseline_loss: torch.Tensor
    final_loss: torch.Tensor
    ratio: torch.Tensor
    reason: torch.Tensor
    fallbacks: int

    @property
    def accepted(self) -> torch.Tensor:
        """(W,) bool: windows whose reason is ``accepted``."""
        return self.reason == ACCEPTED


def one_hot_presence(t_crit: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """Masks (..., 34) present only at t_crit (...) int64."""
    return F.one_hot(t_crit, N_CONTROL).to(dtype)


def _decoded_errors(
    reference_pts: torch.Tensor,
    plan_pos: torch.Tensor,
    plan_vel: torch.Tensor,
    centres: torch.Tensor,
    presence: torch.Tensor,
    radius: float,
    config: DecoderParams,
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """Training loss (B,) and positions-only loss (B,) of the plans decoded with centres (B, M, 2)
    and presence (B, M, 34), all float64, and the decoder's fallback count."""
    result = solve(reference_pts, centres, radius, presence, config)
    full = reconstruction_error(plan_pos, plan_vel, result.positions, result.velocities)
    return full, position_error(plan_pos, result.positions), result.fallbacks


def select(
    reference_pts: torch.Tensor,
    plan_pos: torch.Tensor,
    plan_vel: torch.Tensor,
    centres: torch.Tensor,
    t_crit: torch.Tensor,
    radius: float,
    decoder: DecoderParams,
    rules: SelectionRules = SelectionRules(),
) -> Selection:
    """Select and judge the critical points of W windows at once.

    reference_pts (W, 34, 2) m; plan_pos (W, 233, 2) m and plan_vel (W, 233, 2) m/s, the plans to
    reconstruct; centres (W, N, 2) m, robot frame; t_crit (W, N) int64 in 0 ... 33; radius m.
    Runs without gradients; float32 or float64 inputs, decoded and scored in float64.
    """
    if (
        centres.dim() != 3
        or centres.shape[2] != 2
        or centres.shape[0] != reference_pts.shape[0]
        or centres.shape[1] == 0
    ):
        raise ValueError(
            f"centres must have shape (W, N, 2) with W = {reference_pts.shape[0]} and N >= 1, got {tuple(centres.shape)}"
        )
    if t_crit.shape != centres.shape[:2]:
        raise ValueError(f"t_crit must have shape {tuple(centres.shape[:2])}, got {tuple(t_crit.shape)}")
    if t_crit.numel() and (int(t_crit.min()) < 0 or int(t_crit.max()) >= N_CONTROL):
        raise ValueError(f"t_crit must lie in 0 ... {N_CONTROL - 1}")
    n_windows, n_obstacles = t_crit.shape
    rounds = min(rules.max_obstacles, n_obstacles)
    reference_pts, plan_pos, plan_vel, centres = (
        t.to(torch.float64) for t in (reference_pts, plan_pos, plan_vel, centres)
    )
    device, dtype = reference_pts.device, torch.float64
    order = torch.full((n_windows, rounds), -1, dtype=torch.int64, device=device)
    loss_after = torch.full((n_windows, rounds), float("nan"), dtype=torch.float64, device=device)

    with torch.no_grad():
        absent = torch.zeros(n_windows, 1, N_CONTROL, dtype=dtype, device=device)
        baseline, previous_pos, fallbacks = _decoded_errors(
            reference_pts, plan_pos, plan_vel, centres[:, :1], absent, radius, decoder
        )
        previous = baseline.clone()
        remaining = torch.ones(n_windows, n_obstacles, dtype=torch.bool, device=device)
        active = torch.arange(n_windows, device=device)
        for r in range(rounds):
            if active.numel() == 0:
                break
            n_active, n_left = active.numel(), n_obstacles - r
            candidates = remaining[active].nonzero()[:, 1].view(n_active, n_left)  # (A, n_left)
            chosen = order[active, :r][:, None].expand(-1, n_left, -1)  # (A, n_left, r)
            obstacles = torch.cat((chosen, candidates[..., None]), dim=2).reshape(n_active * n_left, r + 1)
            window = active.repeat_interleave(n_left)  # (A * n_left,)
            error, error_pos, failed = _decoded_errors(
                reference_pts[window],
                plan_pos[window],
                plan_vel[window],
                centres[window[:, None], obstacles],
                one_hot_presence(t_crit[window[:, None], obstacles], dtype),
                radius,
                decoder,
            )
            fallbacks += failed
            best, pick = error.view(n_active, n_left).min(dim=1)
            gain = previous[active] - best
            improved = (gain > ROUNDING * baseline[active]) & (
                gain >= rules.min_improvement * previous[active]
            )
            if r == 0 and rules.keep_first_obstacle:
                improved = torch.ones_like(improved)
            keep = active[improved]
            new = candidates[improved, pick[improved]]
            order[keep, r] = new
            loss_after[keep, r] = best[improved]
            previous[keep] = best[improved]
            previous_pos[keep] = error_pos.view(n_active, n_left)[improved, pick[improved]]
            remaining[keep, new] = False
            active = keep

    n_selected = (order >= 0).sum(dim=1)
    numerator, denominator = (
        (previous, baseline) if rules.loss_ratio == "paper" else (previous_pos, chord_error(plan_pos))
    )
    reason = _judge(
        reference_pts, centres, t_crit, order, n_selected, previous, numerator, denominator, radius, rules
    )
    return Selection(
        order, loss_after, n_selected, baseline, previous, numerator / denominator, reason, fallbacks
    )


def _judge(
    reference_pts: torch.Tensor,
    centres: torch.Tensor,
    t_crit: torch.Tensor,
    order: torch.Tensor,
    n_selected: torch.Tensor,
    final: torch.Tensor,
    numerator: torch.Tensor,
    denominator: torch.Tensor,
    radius: float,
    rules: SelectionRules,
) -> torch.Tensor:
    """The reason (W,) int64 of each window, by the rules in the module docstring, in that order.

    final (W,): the training loss with the chosen obstacles; numerator, denominator (W,): the two
    sides of the ratio rule (``numerator <= max_loss_ratio * denominator`` keeps a window)."""
    chosen = order.clamp(min=0)  # (W, M); slots past n_selected are masked below
    valid = order >= 0
    centre = centres.gather(1, chosen[..., None].expand(-1, -1, 2))  # (W, M, 2)
    when = t_crit.gather(1, chosen)  # (W, M)
    reference = reference_pts.gather(1, when[..., None].expand(-1, -1, 2))  # (W, M, 2)
    distance = torch.linalg.vector_norm(centre - reference, dim=-1)
    too_close = (valid & (distance <= radius + rules.t_crit_clearance)).any(dim=1)
    good_loss = numerator <= rules.max_loss_ratio * denominator
    if rules.absolute_loss_keep is not None:
        good_loss |= final <= rules.absolute_loss_keep
    reason = torch.full_like(n_selected, ACCEPTED)
    reason = torch.where(~good_loss, LOSS_RATIO, reason)
    reason = torch.where(too_close, TOO_CLOSE, reason)
    return torch.where(n_selected == 0, NO_USEFUL_OBSTACLE, reason)
