"""Stage ``filter``: sample critical points from h_psi for every window, select and keep them.

For each evaluated window (every one, or every ``window_stride``-th by window_id, as the public
code evaluates every 4th of the stride-1 windows h_psi trained on), ``draws_per_window`` (S1)
independent draws (slots) of the N obstacles are made by the final network with one-hot masks
(t_crit = argmax of the mask); each slot goes through the greedy forward selection and the
acceptance rules of ``kernels.selection``, and a rejected slot is drawn again up to ``max_tries``
times. Windows are processed ``batch_windows`` at a time, each selection round one decoder batch.

Outputs: ``windows.parquet`` (one row per evaluated window and slot: the losses, the ratio the
acceptance rule tested, how many obstacles were kept, accepted or why not) and
``critical_points.parquet`` (the kept critical points of the accepted slots, in selection order,
window frame). Both name each window by its ``window_id``, its row in ``window/windows.zarr``; a
window that is not evaluated has no row. The manifest counts the acceptance rate, the mean number
of critical points per accepted slot, every drop reason, the slots whose ratio lies within 1 % and
5 % of ``max_loss_ratio`` (how many verdicts a small change of the losses could flip), and the
mean phase-1 and phase-2 reconstruction losses of the evaluated windows (one draw each).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa

from lfhcp_data.config.filter import FilterConfig
from lfhcp_data.kernels.bspline import reference_times
from lfhcp_data.kernels.selection_rules import ACCEPTED, REASONS
from lfhcp_data.layout import CRITICAL_POINTS, FILTER, FILTER_DRAWS, HALLUCINATE, HALLUCINATOR_MODEL, WINDOW
from lfhcp_data.models.device import resolve_device
from lfhcp_data.progress import progress_bar
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.window_plans import read_plans
from lfhcp_data.store.tables import described_field, write_parquet

#: ``windows.parquet`` (FILTER_DRAWS): one row per (window, slot).
DRAWS_SCHEMA = pa.schema(
    [
        described_field("window_id", pa.int64(), "row of the window in window/windows.zarr"),
        described_field("sample", pa.int32(), "slot of the window's draws, 0 ... draws_per_window - 1"),
        described_field(
            "baseline_loss", pa.float64(), "reconstruction loss of the obstacle-free decoded plan"
        ),
        described_field("final_loss", pa.float64(), "reconstruction loss with the selected obstacles"),
        described_field(
            "loss_ratio",
            pa.float64(),
            "the ratio filter.max_loss_ratio bounds (filter.loss_ratio's definition); NaN when both sides are 0",
        ),
        described_field("n_selected", pa.int32(), "obstacles kept by the greedy selection"),
        described_field("accepted", pa.bool_(), "the slot's critical points are kept"),
        described_field(
            "reason", pa.string(), "accepted, or the first rule that rejected it: " + ", ".join(REASONS[1:])
        ),
        described_field("tries", pa.int32(), "draws made for this slot (the accepted one, or max_tries)"),
        described_field(
            "p1_recon_loss",
            pa.float64(),
            "the window's reconstruction loss with the phase-1 network (all obstacles, always present)",
        ),
        described_field(
            "p2_recon_loss",
            pa.float64(),
            "the window's reconstruction loss with the final network (all obstacles, at their critical points only)",
        ),
    ]
)

#: ``critical_points.parquet``: one row per kept critical point of an accepted slot.
CRITICAL_POINTS_SCHEMA = pa.schema(
    [
        described_field("window_id", pa.int64(), "row of the window in window/windows.zarr"),
        described_field("sample", pa.int32(), "slot of the window's draws"),
        described_field("rank", pa.int32(), "order of selection, 0 = the obstacle that helped most"),
        described_field("obstacle", pa.int32(), "index of the network head that drew it (0 ... N-1)"),
        described_field("x", pa.float64(), "centre x, robot frame of the window's base pose", "m"),
        described_field("y", pa.float64(), "centre y, robot frame of the window's base pose", "m"),
        described_field("t_crit_index", pa.int32(), "reference-time index of the critical point (0 ... 33)"),
        described_field(
            "t_crit_s", pa.float64(), "plan time of the critical point, (t_crit_index - 1) x 0.15 s", "s"
        ),
        described_field("loss_after", pa.float64(), "reconstruction loss once this obstacle was added"),
    ]
)


@dataclass
class _Columns:
    """Rows gathered chunk by chunk, as numpy arrays per column."""

    parts: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def add(self, **columns: np.ndarray) -> None:
        for name, values in columns.items():
            self.parts.setdefault(name, []).append(np.asarray(values))

    def table(self, schema: pa.Schema) -> pa.Table:
        data = {
            f.name: pa.array(np.concatenate(self.parts[f.name]) if f.name in self.parts else [], f.type)
            for f in schema
        }
        return pa.Table.from_pydict(data, schema=schema)


def _add_rows(
    per_slot: _Columns,
    points: _Columns,
    ids: np.ndarray,
    s1: int,
    result: dict,
    p1_loss: np.ndarray,
    p2_loss: np.ndarray,
    times: np.ndarray,
) -> None:
    """Append one chunk's rows: windows ``ids`` (W,), S1 slots each, with ``draw_and_select``'s
    result over the W x S1 slots (window-major), the windows' P1 / P2 losses (W,) and the
    reference times (34,) s."""
    window_id, sample = ids.repeat(s1), np.tile(np.arange(s1), len(ids))
    accepted = (result["reason"] == ACCEPTED).numpy()
    per_slot.add(
        window_id=window_id,
        sample=sample,
        baseline_loss=result["baseline_loss"].numpy(),
        final_loss=result["final_loss"].numpy(),
        loss_ratio=result["ratio"].numpy(),
        n_selected=result["n_selected"].numpy(),
        accepted=accepted,
        reason=np.array(REASONS, dtype=object)[result["reason"].numpy()],
        tries=result["tries"].numpy(),
        p1_recon_loss=p1_loss.repeat(s1),
        p2_recon_loss=p2_loss.repeat(s1),
    )
    order = result["order"].numpy()
    slot, rank = np.nonzero((order >= 0) & accepted[:, None])
    obstacle = order[slot, rank]
    centre = result["centres"].numpy()[slot, obstacle]
    t_crit = result["t_crit"].numpy()[slot, obstacle]
    points.add(
        window_id=window_id[slot],
        sample=sample[slot],
        rank=rank,
        obstacle=obstacle,
        x=centre[:, 0],
        y=centre[:, 1],
        t_crit_index=t_crit,
        t_crit_s=times[t_crit],
        loss_after=result["loss_after"].numpy()[slot, rank],
    )


class FilterStage(Stage[FilterConfig]):
    """Sample critical points from h_psi, keep the few that make each plan, and the windows they make."""

    name = FILTER
    upstream = (WINDOW, HALLUCINATE)
    uses = frozenset({"device"})

    def run(self, ctx: StageContext[FilterConfig]) -> StageResult:
        import torch  # here, not at the top: listing or planning the stage loads no torch

        from lfhcp_data.models.checkpoint import load_model
        from lfhcp_data.models.critical import draw_and_select
        from lfhcp_data.models.hallucinator import MaskMode
        from lfhcp_data.models.reconstruct import critical_mask, phase_reconstructions

        config = ctx.config
        device = resolve_device(ctx.options.device)
        trained = load_model(ctx.upstream_dir(HALLUCINATE) / HALLUCINATOR_MODEL, device)
        plans = read_plans(ctx.upstream_dir(WINDOW), device)
        evaluated = torch.arange(0, len(plans), config.window_stride)
        rules = config.rules()
        mode = critical_mask(trained.config) if config.time_from == "sample" else MaskMode("argmax")
        draws = torch.Generator(device=device).manual_seed(config.seed)
        report = torch.Generator(device=device).manual_seed(config.seed + 1)
        times = reference_times(trained.config.decoder.knot_dt)
        per_slot, points = _Columns(), _Columns()
        fallbacks = 0
        s1, n_windows, n_accepted = config.draws_per_window, len(evaluated), 0
        with progress_bar(ctx.options.console, "filter", n_windows, unit="windows") as bar:
            for start in range(0, n_windows, config.batch_windows):
                ids = evaluated[start : start + config.batch_windows]
                chunk = plans.take(ids)
                p1, p2 = phase_reconstructions(trained.phase1, trained.final, chunk, trained.config, report)
                result = draw_and_select(
                    trained,
                    chunk.take(torch.arange(len(ids)).repeat_interleave(s1)),
                    mode,
                    rules,
                    config.max_tries,
                    draws,
                )
                fallbacks += int(result["fallbacks"]) + p1.decoded.fallbacks + p2.decoded.fallbacks
                _add_rows(
                    per_slot,
                    points,
                    ids.numpy(),
                    s1,
                    result,
                    p1.loss.cpu().numpy(),
                    p2.loss.cpu().numpy(),
                    times,
                )
                n_accepted += int(per_slot.parts["accepted"][-1].sum())
                bar.advance(len(ids), status=f"accepted {n_accepted}/{(start + len(ids)) * s1}")

        windows_table = per_slot.table(DRAWS_SCHEMA)
        points_table = points.table(CRITICAL_POINTS_SCHEMA)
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
        )

    @staticmethod
    def _counts(
        windows_table: pa.Table, points_table: pa.Table, fallbacks: int, threshold: float
    ) -> dict[str, float]:
        reasons = windows_table.column("reason").to_numpy(zero_copy_only=False)
        accepted = windows_table.column("accepted").to_numpy()
        slots = max(len(accepted), 1)
        counts = {
            "acceptance_rate": float(accepted.sum() / slots),
            "mean_critical_points": float(points_table.num_rows / accepted.sum()) if accepted.any() else 0.0,
            "mean_tries": float(windows_table.column("tries").to_numpy().mean()) if len(accepted) else 0.0,
            "decoder_fallbacks": float(fallbacks),
        }
        for reason in REASONS[1:]:
            counts[f"rejected_{reason}"] = float((reasons == reason).sum())
        offset = np.abs(
            windows_table.column("loss_ratio").to_numpy() / threshold - 1
        )  # NaN ratios are near nothing
        for share in (1, 5):
            counts[f"ratio_within_{share}pct_of_threshold"] = float((offset <= share / 100).sum())
        for phase in ("p1", "p2"):
            values = windows_table.column(f"{phase}_recon_loss").to_numpy()
            if len(values):
                counts[f"{phase}_recon_loss_mean"] = float(values.mean())
        return counts
