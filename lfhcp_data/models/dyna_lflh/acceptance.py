"""Dyna-LfLH's draws judged for the filter: every obstacle kept, the window kept by LfH-CP's rules.

The paper's Dyna-LfLH column keeps all N obstacles of each window (its tracks are shaped
(windows, 3 obstacles, steps): ``visualization/coverage_metric.ipynb`` cell 2), so no greedy
selection runs. A draw is judged as ``kernels.selection`` judges an LfH-CP slot, the public
rules of ``LfH/eval.py`` carried over to moving obstacles:

- ``too_close_at_t_crit``: an obstacle's rolled-out centre lies within radius + t_crit_clearance of
  the reference point of the same reference time, at any of the 34 (``reference_collision_checker``,
  ``LfH/eval.py:91-97``, there at the obstacle's one critical time; here it is present at all);
- ``loss_ratio``: the ratio ``rules.loss_ratio`` defines (final over obstacle-free loss, or the public
  positions-only loss over the chord, ``LfH/eval.py:118-141``) above ``max_loss_ratio``, unless the
  final loss is at most ``absolute_loss_keep``.

A rejected slot is drawn again, up to ``max_tries`` draws (``LfH/eval.py:218-232``).
"""

from __future__ import annotations

import torch

from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.kernels.selection import chord_error, position_error, reconstruction_error
from lfhcp_data.kernels.selection_rules import ACCEPTED, LOSS_RATIO, TOO_CLOSE, SelectionRules
from lfhcp_data.models.dyna_lflh.trained import TrainedMotionModel
from lfhcp_data.models.dyna_lflh.training import decode_moving, rolled_out
from lfhcp_data.models.plans import Plans


def judge(
    plans: Plans,
    positions: torch.Tensor,
    final: torch.Tensor,
    final_pos: torch.Tensor,
    baseline: torch.Tensor,
    radius: float,
    rules: SelectionRules,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The ratio (W,) and the reason (W,) int64 into ``REASONS`` of W draws.

    positions (W, N, 34, 2) m; final, final_pos, baseline (W,): the training loss and the
    positions-only loss with the obstacles, and the training loss of the obstacle-free plan."""
    numerator, denominator = (
        (final, baseline) if rules.loss_ratio == "paper" else (final_pos, chord_error(plans.plan_pos))
    )
    distance = torch.linalg.vector_norm(positions - plans.reference_pts[:, None], dim=-1)  # (W, N, 34)
    too_close = (distance <= radius + rules.t_crit_clearance).flatten(1).any(dim=1)
    good_loss = numerator <= rules.max_loss_ratio * denominator
    if rules.absolute_loss_keep is not None:
        good_loss |= final <= rules.absolute_loss_keep
    reason = torch.full(final.shape, ACCEPTED, dtype=torch.int64, device=final.device)
    reason = torch.where(~good_loss, LOSS_RATIO, reason)
    return numerator / denominator, torch.where(too_close, TOO_CLOSE, reason)


def draw_and_judge(
    trained: TrainedMotionModel,
    slots: Plans,
    rules: SelectionRules,
    max_tries: int,
    generator: torch.Generator,
) -> dict[str, torch.Tensor]:
    """Draw and judge every slot (K windows), drawing rejected ones again up to ``max_tries`` times.

    Returns per-slot tensors on the CPU: centres and velocities (K, N, 2) of the kept draw (the
    last one where none was accepted), baseline_loss, final_loss, ratio (K,) float64, reason and
    tries (K,) int64; and fallbacks, the decoder samples that did not converge."""
    config = trained.config
    radius, params = config.obstacle_radius, config.decoder.params()
    plans64 = Plans(
        *(t.to(torch.float64) for t in (slots.encoder, slots.plan_pos, slots.plan_vel, slots.reference_pts))
    )
    out: dict[str, torch.Tensor] = {}
    with torch.no_grad():
        absent = torch.zeros(
            len(slots), 1, N_CONTROL, dtype=torch.float64, device=plans64.reference_pts.device
        )
        empty = solve(plans64.reference_pts, plans64.reference_pts[:, :1], radius, absent, params)
        baseline = reconstruction_error(plans64.plan_pos, plans64.plan_vel, empty.positions, empty.velocities)
        fallbacks = empty.fallbacks
        pending = torch.arange(len(slots))
        for attempt in range(1, max_tries + 1):
            batch = plans64.take(pending)
            drawn = trained.final(slots.take(pending).encoder, True, generator)
            positions = rolled_out(drawn, config).to(torch.float64)
            decoded = decode_moving(positions, batch, config)
            fallbacks += decoded.fallbacks
            final = reconstruction_error(
                batch.plan_pos, batch.plan_vel, decoded.positions, decoded.velocities
            )
            final_pos = position_error(batch.plan_pos, decoded.positions)
            ratio, reason = judge(
                batch, positions, final, final_pos, baseline[pending.to(baseline.device)], radius, rules
            )
            values = {
                "centres": drawn.centres,
                "velocities": drawn.velocities,
                "final_loss": final,
                "ratio": ratio,
                "reason": reason,
                "tries": torch.full_like(reason, attempt),
            }
            for name, value in values.items():
                on_cpu = value.cpu()
                if name not in out:
                    out[name] = torch.empty((len(slots), *on_cpu.shape[1:]), dtype=on_cpu.dtype)
                out[name][pending] = on_cpu
            pending = pending[(reason != ACCEPTED).cpu()]
            if pending.numel() == 0:
                break
    out["baseline_loss"] = baseline.cpu()
    out["fallbacks"] = torch.tensor(fallbacks)
    return out
