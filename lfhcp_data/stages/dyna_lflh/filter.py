"""Stage ``filter`` of the Dyna-LfLH method: draw every window's moving obstacles and judge them.

Per evaluated window (every ``window_stride``-th), ``draws_per_window`` slots each draw the N
obstacles (centre at t0 and velocity) from the final network and are judged by
``models.dyna_lflh.acceptance`` (all N kept, no greedy selection), a rejected slot drawn again up
to ``max_tries`` times. Outputs are LfH-CP's tables (``stages.filter``), so the report reads them:
``windows.parquet`` (n_selected = N for every slot) and ``critical_points.parquet``, one row per
obstacle of an accepted slot (rank = head index, x, y its centre at t0, t_crit_index the t0
index), with two columns more: ``vx``, ``vy``, its velocity (m/s), what ``sample`` moves it by.
``max_obstacles``, ``min_improvement``, ``keep_first_obstacle`` and ``time_from`` are unused.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from lfhcp_data.config.filter import FilterConfig
from lfhcp_data.kernels.bspline import reference_times
from lfhcp_data.kernels.selection_rules import ACCEPTED, REASONS
from lfhcp_data.layout import CRITICAL_POINTS, FILTER_DRAWS, HALLUCINATE, HALLUCINATOR_MODEL, WINDOW
from lfhcp_data.models.device import resolve_device
from lfhcp_data.progress import progress_bar
from lfhcp_data.stages.base import StageContext, StageResult
from lfhcp_data.stages.filter import CRITICAL_POINTS_SCHEMA, DRAWS_SCHEMA, FilterStage, _Columns
from lfhcp_data.stages.window_plans import read_plans
from lfhcp_data.store.tables import described_field, write_parquet

#: ``critical_points.parquet`` of a Dyna-LfLH run: LfH-CP's columns plus each obstacle's velocity.
MOVING_POINTS_SCHEMA = pa.schema(
    [
        *CRITICAL_POINTS_SCHEMA,
        described_field("vx", pa.float64(), "velocity x, robot frame of the window's base pose", "m/s"),
        described_field("vy", pa.float64(), "velocity y, robot frame of the window's base pose", "m/s"),
    ]
)


def _add_rows(
    per_slot: _Columns,
    points: _Columns,
    ids: np.ndarray,
    s1: int,
    result: dict,
    p1_loss: np.ndarray,
    t0: int,
    t0_s: float,
) -> None:
    """Append one chunk's rows: windows ``ids`` (W,), S1 slots each (window-major), ``draw_and_judge``'s
    result over the W x S1 slots and the windows' phase-1 losses (W,)."""
    window_id, sample = ids.repeat(s1), np.tile(np.arange(s1), len(ids))
    reason = result["reason"].numpy()
    accepted = reason == ACCEPTED
    centres, velocities = result["centres"].numpy(), result["velocities"].numpy()
    n = centres.shape[1]
    final = result["final_loss"].numpy()
    per_slot.add(
        window_id=window_id,
        sample=sample,
        baseline_loss=result["baseline_loss"].numpy(),
        final_loss=final,
        loss_ratio=result["ratio"].numpy(),
        n_selected=np.full(len(window_id), n),
        accepted=accepted,
        reason=np.array(REASONS, dtype=object)[reason],
        tries=result["tries"].numpy(),
        p1_recon_loss=p1_loss.repeat(s1),
        p2_recon_loss=final,
    )
    slot = np.flatnonzero(accepted).repeat(n)
    obstacle = np.tile(np.arange(n), int(accepted.sum()))
    points.add(
        window_id=window_id[slot],
        sample=sample[slot],
        rank=obstacle,
        obstacle=obstacle,
        x=centres[slot, obstacle, 0],
        y=centres[slot, obstacle, 1],
        t_crit_index=np.full(len(slot), t0),
        t_crit_s=np.full(len(slot), t0_s),
        loss_after=final[slot],
        vx=velocities[slot, obstacle, 0],
        vy=velocities[slot, obstacle, 1],
    )


class MotionFilterStage(FilterStage):
    """Draw each window's moving obstacles from Dyna-LfLH's h_psi and keep the windows they make."""

    def run(self, ctx: StageContext[FilterConfig]) -> StageResult:
        import torch

        from lfhcp_data.kernels.selection import reconstruction_error
        from lfhcp_data.models.dyna_lflh.acceptance import draw_and_judge
        from lfhcp_data.models.dyna_lflh.trained import load_motion_model
        from lfhcp_data.models.dyna_lflh.training import draw_and_decode

        config = ctx.config
        device = resolve_device(ctx.options.device)
        trained = load_motion_model(ctx.upstream_dir(HALLUCINATE) / HALLUCINATOR_MODEL, device)
        plans = read_plans(ctx.upstream_dir(WINDOW), device)
        evaluated = torch.arange(0, len(plans), config.window_stride)
        rules = config.rules()
        draws = torch.Generator(device=device).manual_seed(config.seed)
        report = torch.Generator(device=device).manual_seed(config.seed + 1)
        t0 = trained.config.t0_index
        t0_s = float(reference_times(trained.config.decoder.knot_dt)[t0])
        per_slot, points = _Columns(), _Columns()
        fallbacks = 0
        s1, n_windows, n_accepted = config.draws_per_window, len(evaluated), 0
        with progress_bar(ctx.options.console, "filter", n_windows, unit="windows") as bar:
            for start in range(0, n_windows, config.batch_windows):
                ids = evaluated[start : start + config.batch_windows]
                chunk = plans.take(ids)
                with torch.no_grad():
                    p1 = draw_and_decode(trained.phase1, chunk, False, trained.config, report)[2]
                p1_loss = reconstruction_error(chunk.plan_pos, chunk.plan_vel, p1.positions, p1.velocities)
                result = draw_and_judge(
                    trained,
                    chunk.take(torch.arange(len(ids)).repeat_interleave(s1)),
                    rules,
                    config.max_tries,
                    draws,
                )
                fallbacks += int(result["fallbacks"]) + p1.fallbacks
                _add_rows(per_slot, points, ids.numpy(), s1, result, p1_loss.cpu().numpy(), t0, t0_s)
                n_accepted += int(per_slot.parts["accepted"][-1].sum())
                bar.advance(len(ids), status=f"accepted {n_accepted}/{(start + len(ids)) * s1}")

        windows_table = per_slot.table(DRAWS_SCHEMA)
        points_table = points.table(MOVING_POINTS_SCHEMA)
        write_parquet(windows_table, ctx.out / FILTER_DRAWS)
        write_parquet(points_table, ctx.out / CRITICAL_POINTS)
        return StageResult(
            rows={
                "windows": n_windows,
                "slots": windows_table.num_rows,
                "accepted": n_accepted,
                "critical_points": points_table.num_rows,
            },
            counts=self._counts(windows_table, points_table, fallbacks, config.max_loss_ratio),
            extra={"method": trained.config.method},
        )
