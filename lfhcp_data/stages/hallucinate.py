"""Stage ``hallucinate``: train h_psi on the windows, phase 1 (where) then phase 2 (when).

Outputs, in the stage folder:

- ``model.pt``: the configuration and the final and end-of-phase-1 state dicts (``torch.load``
  with ``weights_only=True``; ``lfhcp_data.models.checkpoint.load_model`` rebuilds both networks);
- ``training_log.parquet``: one row per epoch, every loss term, the weights, tau, timing;
- ``reconstructions.zarr``: phase-1 and phase-2 reconstructions of a fixed sample of held-out
  windows, for the report's figure (the paper's Fig. 5).

While training, ``checkpoint.pt`` is replaced every ``checkpoint_every`` epochs; a killed run
resumes from it (the runner keeps a partial folder of the same fingerprint) and it is deleted once
the outputs are written.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.layout import (
    HALLUCINATE,
    HALLUCINATE_CHECKPOINT,
    HALLUCINATE_LOG,
    HALLUCINATOR_MODEL,
    RECONSTRUCTIONS,
    WINDOW,
)
from lfhcp_data.models.device import resolve_device
from lfhcp_data.progress import progress_bar
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.window_plans import read_plans
from lfhcp_data.store.arrays import create_array, open_new_group
from lfhcp_data.store.atomic import remove, staged_path
from lfhcp_data.store.location import StorePath
from lfhcp_data.store.tables import described_field, write_parquet

if TYPE_CHECKING:
    import torch

    from lfhcp_data.models.training import Trainer

#: ``training_log.parquet``: one row per epoch; loss terms are unweighted batch means.
TRAINING_LOG_SCHEMA = pa.schema(
    [
        described_field("epoch", pa.int64(), "epoch, from 0"),
        described_field("phase", pa.int8(), "1: where (masks all ones); 2: when (Gumbel-softmax masks)"),
        described_field("tau", pa.float64(), "Gumbel-softmax temperature; null in phase 1", nullable=True),
        described_field("hard", pa.bool_(), "masks are one-hot (straight-through)"),
        described_field(
            "recon_loss", pa.float64(), "reconstruction loss through the decoder, positions and velocities"
        ),
        described_field("prior_loss", pa.float64(), "prior on the obstacle centres, unweighted"),
        described_field(
            "obstacle_overlap_loss",
            pa.float64(),
            "obstacle-obstacle overlap weighted by co-occurrence, unweighted",
        ),
        described_field(
            "plan_overlap_loss",
            pa.float64(),
            "obstacle-plan overlap within the clearance, weighted by the mask, unweighted",
        ),
        described_field("total_loss", pa.float64(), "recon + the weighted regularisers: what was minimised"),
        described_field(
            "val_recon_loss",
            pa.float64(),
            "recon_loss of the held-out windows; null without any",
            nullable=True,
        ),
        described_field("prior_weight", pa.float64(), "weight of prior_loss in total_loss this epoch"),
        described_field(
            "obstacle_overlap_weight", pa.float64(), "weight of obstacle_overlap_loss this epoch"
        ),
        described_field("plan_overlap_weight", pa.float64(), "weight of plan_overlap_loss this epoch"),
        described_field("lr", pa.float64(), "AdamW learning rate"),
        described_field("steps", pa.int32(), "optimiser steps this epoch"),
        described_field(
            "decoder_fallbacks", pa.int64(), "decoder samples that did not converge (given the straight line)"
        ),
        described_field("wall_time_s", pa.float64(), "time of the epoch including validation", unit="s"),
    ]
)

#: ``reconstructions.zarr``: per-sample arrays (axis 0: the sampled window) -> description.
RECONSTRUCTION_ARRAYS = {
    "window_id": "row of the window in window/windows.zarr",
    "plan_pos": "(S, 233, 2) m: the plan p",
    "plan_vel": "(S, 233, 2) m/s",
    "reference_pts": "(S, 34, 2) m",
    "p1_positions": "(S, 233, 2) m: the plan decoded from the phase-1 network's obstacles, always present",
    "p1_velocities": "(S, 233, 2) m/s",
    "p1_centres": "(S, N, 2) m: obstacle centres drawn by the phase-1 network",
    "p1_loss": "(S,) reconstruction loss of the phase-1 plan",
    "p2_positions": "(S, 233, 2) m: the plan decoded from the final network's obstacles at their critical points only",
    "p2_velocities": "(S, 233, 2) m/s",
    "p2_centres": "(S, N, 2) m: obstacle centres drawn by the final network",
    "p2_presence": "(S, N, 34): the one-hot masks given to the decoder",
    "p2_t_crit": "(S, N) int64: critical reference-time index of each obstacle (0 ... 33)",
    "p2_loss": "(S,) reconstruction loss of the phase-2 plan",
}


def _status(row: dict, total: int) -> str:
    tau = "" if math.isnan(row["tau"]) else f" tau {row['tau']:.3g}{' hard' if row['hard'] else ''}"
    return (
        f"epoch {row['epoch'] + 1}/{total} P{row['phase']}{tau} recon {row['recon_loss']:.3g} "
        f"val {row['val_recon_loss']:.3g} total {row['total_loss']:.3g}"
    )


def _log_table(log: list[dict]) -> pa.Table:
    columns = {}
    for f in TRAINING_LOG_SCHEMA:
        values = [row[f.name] for row in log]
        if f.nullable:
            values = [None if isinstance(v, float) and math.isnan(v) else v for v in values]
        columns[f.name] = pa.array(values, f.type)
    return pa.Table.from_pydict(columns, schema=TRAINING_LOG_SCHEMA)


def _sample_windows(trainer: Trainer, count: int) -> np.ndarray:
    """The report's windows: held-out ones first, then training ones, in index order."""
    return np.concatenate([trainer.val_index, trainer.train_index])[:count]


def _write_reconstructions(
    path: StorePath, trainer: Trainer, result_phase1: dict[str, torch.Tensor], config: HallucinateConfig
) -> dict[str, float]:
    """Write ``reconstructions.zarr``; return the mean P1 and P2 losses of its windows."""
    import torch

    from lfhcp_data.models.hallucinator import Hallucinator
    from lfhcp_data.models.reconstruct import phase_reconstructions

    ids = _sample_windows(trainer, config.reconstruction_windows)
    if not len(ids):  # nothing asked for: an empty group, so readers find the file
        with staged_path(path) as tmp:
            create_array(
                open_new_group(tmp, attributes={"obstacle_radius": config.obstacle_radius}),
                "window_id",
                (0,),
                "int64",
                1,
                1,
            )
        return {}
    phase1 = Hallucinator.from_config(config).to(trainer.device)
    phase1.load_state_dict(result_phase1)
    plans = trainer.plans.take(torch.as_tensor(ids))
    generator = torch.Generator(device=trainer.device).manual_seed(config.seed + 3)
    p1, p2 = phase_reconstructions(phase1.eval(), trainer.model.eval(), plans, config, generator)
    arrays: dict[str, np.ndarray | torch.Tensor] = {
        "window_id": ids.astype(np.int64),
        "plan_pos": plans.plan_pos,
        "plan_vel": plans.plan_vel,
        "reference_pts": plans.reference_pts,
        "p1_positions": p1.decoded.positions,
        "p1_velocities": p1.decoded.velocities,
        "p1_centres": p1.drawn.centres,
        "p1_loss": p1.loss,
        "p2_positions": p2.decoded.positions,
        "p2_velocities": p2.decoded.velocities,
        "p2_centres": p2.drawn.centres,
        "p2_presence": p2.drawn.presence,
        "p2_t_crit": p2.drawn.t_crit,
        "p2_loss": p2.loss,
    }
    with staged_path(path) as tmp:
        group = open_new_group(
            tmp,
            attributes={
                "obstacle_radius": config.obstacle_radius,
                "n_obstacles": config.n_obstacles,
                "frame": "robot frame of each window's base pose",
                "arrays": RECONSTRUCTION_ARRAYS,
            },
        )
        for name, value in arrays.items():
            data = value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else value
            create_array(group, name, data.shape, data.dtype, max(1, len(ids)), 1)[...] = data
    return {
        "reconstruction_p1_loss_mean": float(p1.loss.mean()),
        "reconstruction_p2_loss_mean": float(p2.loss.mean()),
    }


class HallucinateStage(Stage[HallucinateConfig]):
    """Train the hallucination network h_psi (phase 1 where, phase 2 when) on the windows."""

    name = HALLUCINATE
    upstream = (WINDOW,)
    uses = frozenset({"device"})

    def run(self, ctx: StageContext[HallucinateConfig]) -> StageResult:
        from lfhcp_data.models.training import Trainer  # torch loads when the stage runs, not when listed

        device = resolve_device(ctx.options.device)
        plans = read_plans(ctx.upstream_dir(WINDOW), device)
        trainer = Trainer(ctx.config, plans, device, ctx.out / HALLUCINATE_CHECKPOINT)
        return train_and_write(ctx, ctx.config, trainer, _write_reconstructions, {"device": str(device)})


def train_and_write(
    ctx: StageContext[Any],
    config: HallucinateConfig,
    trainer: Trainer,
    write_reconstructions: Callable[..., dict[str, float]],
    extra: dict[str, Any],
) -> StageResult:
    """Run ``trainer`` (resuming its checkpoint) to ``config.total_epochs`` under a progress bar, then
    write what every hallucination method's stage writes: the model, the training log, the
    reconstructions (``write_reconstructions(folder, trainer, phase1_state, config)`` returns their
    counts), and drop the checkpoint. The result counts the windows, losses and time; ``extra`` goes
    into the manifest as it is."""
    from lfhcp_data.models.checkpoint import save_model

    total = config.total_epochs
    with progress_bar(ctx.options.console, "hallucinate", total, unit="epochs") as bar:
        bar.advance(
            trainer.next_epoch,
            status=f"resumed at epoch {trainer.next_epoch}" if trainer.next_epoch else "",
        )
        result = trainer.run(lambda row: bar.advance(1, status=_status(row, total)))
    save_model(ctx.out / HALLUCINATOR_MODEL, config, result.model.state_dict(), result.phase1_state)
    write_parquet(_log_table(result.log), ctx.out / HALLUCINATE_LOG)
    report = write_reconstructions(ctx.out / RECONSTRUCTIONS, trainer, result.phase1_state, config)
    remove(ctx.out / HALLUCINATE_CHECKPOINT)
    last = result.log[-1]
    finals = {
        f"final_{key}": last[key]
        for key in ("recon_loss", "val_recon_loss", "total_loss")
        if not math.isnan(last[key])
    }
    return StageResult(
        rows={
            "epochs": len(result.log),
            "training_windows": len(trainer.train_index),
            "validation_windows": len(trainer.val_index),
        },
        counts={
            **finals,
            "decoder_fallbacks": float(sum(row["decoder_fallbacks"] for row in result.log)),
            "training_time_s": float(sum(row["wall_time_s"] for row in result.log)),
            **report,
        },
        extra=extra,
    )
