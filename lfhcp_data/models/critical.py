"""Critical points from a trained h_psi: draw every slot's obstacles, select the few that make its
plan (``kernels.selection``), and draw a rejected slot again, up to a number of tries.

The ``filter`` stage runs this over every evaluated window; it is here, beside the network, so the
stage itself loads no torch until it runs.
"""

from __future__ import annotations

import torch

from lfhcp_data.kernels.selection import select
from lfhcp_data.kernels.selection_rules import SelectionRules
from lfhcp_data.models.checkpoint import TrainedModel
from lfhcp_data.models.hallucinator import MaskMode
from lfhcp_data.models.plans import Plans


def draw_and_select(
    trained: TrainedModel,
    slots: Plans,
    mode: MaskMode,
    rules: SelectionRules,
    max_tries: int,
    generator: torch.Generator,
) -> dict:
    """Draw, select and judge every slot, redrawing rejected ones up to ``max_tries`` times.

    Returns per-slot tensors (on the CPU): the selection's fields, the drawn centres (K, N, 2) and
    t_crit (K, N) of the kept draw, and tries (K,).
    """
    config = trained.config
    out: dict[str, torch.Tensor] = {}
    pending = torch.arange(len(slots))
    fallbacks = 0
    for attempt in range(1, max_tries + 1):
        batch = slots.take(pending)
        with torch.no_grad():
            drawn = trained.final(batch.encoder, mode, generator)
        selection = select(
            batch.reference_pts,
            batch.plan_pos,
            batch.plan_vel,
            drawn.centres,
            drawn.t_crit,
            config.obstacle_radius,
            config.decoder.params(),
            rules,
        )
        fallbacks += selection.fallbacks
        values = {
            "order": selection.order,
            "loss_after": selection.loss_after,
            "n_selected": selection.n_selected,
            "baseline_loss": selection.baseline_loss,
            "final_loss": selection.final_loss,
            "ratio": selection.ratio,
            "reason": selection.reason,
            "centres": drawn.centres,
            "t_crit": drawn.t_crit,
            "tries": torch.full_like(selection.n_selected, attempt),
        }
        for name, value in values.items():
            on_cpu = value.cpu()
            if name not in out:
                out[name] = torch.empty((len(slots), *on_cpu.shape[1:]), dtype=on_cpu.dtype)
            out[name][pending] = on_cpu
        pending = pending[~selection.accepted.cpu()]
        if pending.numel() == 0:
            break
    out["fallbacks"] = torch.tensor(fallbacks)
    return out
