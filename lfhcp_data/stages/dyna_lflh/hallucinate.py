"""Stage ``hallucinate`` of the Dyna-LfLH method: train h_psi with the velocity head on the windows.

The outputs are LfH-CP's (``stages.hallucinate``), so the report reads them unchanged:
``model.pt`` (``models.checkpoint`` format, its configuration saying ``method = "dyna-lflh"``),
``training_log.parquet`` (tau null, hard false) and ``reconstructions.zarr``, whose phase-1
arrays are the static network's and whose phase-2 arrays are the final network's moving draw:
``p2_centres`` the centres at t0, ``p2_presence`` all ones and ``p2_t_crit`` the t0 index.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.errors import InputError
from lfhcp_data.kernels.bspline import N_CONTROL
from lfhcp_data.layout import (
    HALLUCINATE_CHECKPOINT,
    WINDOW,
)
from lfhcp_data.models.device import resolve_device
from lfhcp_data.stages.base import StageContext, StageResult
from lfhcp_data.stages.hallucinate import RECONSTRUCTION_ARRAYS, HallucinateStage, train_and_write
from lfhcp_data.stages.window_plans import read_plans
from lfhcp_data.store.arrays import create_array, open_new_group
from lfhcp_data.store.atomic import staged_path
from lfhcp_data.store.location import StorePath

if TYPE_CHECKING:
    import torch

    from lfhcp_data.models.dyna_lflh.training import MotionTrainer


def motion_config(config: HallucinateConfig) -> DynaLfLHConfig:
    """``config`` as the Dyna-LfLH configuration it must be; an InputError otherwise."""
    if not isinstance(config, DynaLfLHConfig):
        raise InputError(
            "[hallucinate]", "method", "is not dyna-lflh", "set hallucinate.method = dyna-lflh for this stage"
        )
    return config


def _write_reconstructions(
    path: StorePath, trainer: MotionTrainer, phase1_state: dict[str, torch.Tensor], config: DynaLfLHConfig
) -> dict[str, float]:
    """Write ``reconstructions.zarr`` (LfH-CP's arrays); return the mean P1 and P2 losses of its windows."""
    import torch

    from lfhcp_data.kernels.selection import reconstruction_error
    from lfhcp_data.models.dyna_lflh.network import MotionHallucinator
    from lfhcp_data.models.dyna_lflh.training import draw_and_decode

    ids = np.concatenate([trainer.val_index, trainer.train_index])[: config.reconstruction_windows]
    attributes: dict = {"obstacle_radius": config.obstacle_radius}
    if not len(ids):
        with staged_path(path) as tmp:
            create_array(open_new_group(tmp, attributes=attributes), "window_id", (0,), "int64", 1, 1)
        return {}
    phase1 = MotionHallucinator.from_config(config).to(trainer.device)
    phase1.load_state_dict(phase1_state)
    plans = trainer.plans.take(torch.as_tensor(ids))
    generator = torch.Generator(device=trainer.device).manual_seed(config.seed + 3)
    final = trainer.model
    assert isinstance(final, MotionHallucinator)
    arrays: dict[str, np.ndarray | torch.Tensor] = {
        "window_id": ids.astype(np.int64),
        "plan_pos": plans.plan_pos,
        "plan_vel": plans.plan_vel,
        "reference_pts": plans.reference_pts,
    }
    losses = {}
    with torch.no_grad():
        for phase, network, moving in (("p1", phase1.eval(), False), ("p2", final.eval(), True)):
            drawn, _, decoded, _ = draw_and_decode(network, plans, moving, config, generator)
            loss = reconstruction_error(plans.plan_pos, plans.plan_vel, decoded.positions, decoded.velocities)
            arrays |= {
                f"{phase}_positions": decoded.positions,
                f"{phase}_velocities": decoded.velocities,
                f"{phase}_centres": drawn.centres,
                f"{phase}_loss": loss,
            }
            losses[f"reconstruction_{phase}_loss_mean"] = float(loss.mean())
    n, k = drawn.centres.shape[:2]
    arrays["p2_presence"] = torch.ones(n, k, N_CONTROL)
    arrays["p2_t_crit"] = torch.full((n, k), config.t0_index, dtype=torch.int64)
    with staged_path(path) as tmp:
        group = open_new_group(
            tmp,
            attributes={
                **attributes,
                "n_obstacles": config.n_obstacles,
                "method": config.method,
                "frame": "robot frame of each window's base pose",
                "arrays": RECONSTRUCTION_ARRAYS,
            },
        )
        for name, value in arrays.items():
            data = value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else value
            create_array(group, name, data.shape, data.dtype, max(1, len(ids)), 1)[...] = data
    return losses


class MotionHallucinateStage(HallucinateStage):
    """Train Dyna-LfLH's h_psi (phase 1 static, phase 2 moving obstacles) on the windows."""

    def run(self, ctx: StageContext[HallucinateConfig]) -> StageResult:
        from lfhcp_data.models.dyna_lflh.training import MotionTrainer

        config = motion_config(ctx.config)
        device = resolve_device(ctx.options.device)
        plans = read_plans(ctx.upstream_dir(WINDOW), device)
        trainer = MotionTrainer(config, plans, device, ctx.out / HALLUCINATE_CHECKPOINT)
        extra = {"device": str(device), "method": config.method}
        return train_and_write(ctx, config, trainer, _write_reconstructions, extra)
