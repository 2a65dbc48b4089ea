"""The ``coverage`` stage: one streamed pass over the run's rendered dataset, written as
``coverage.json`` and ``coverage.parquet`` (see the package notes)."""

from __future__ import annotations

from lfhcp_data.config.coverage import CoverageConfig
from lfhcp_data.layout import COVERAGE, COVERAGE_DOCUMENT, COVERAGE_TABLE, FILTER, RENDER, WINDOW
from lfhcp_data.stages.base import Stage, StageContext, StageResult
from lfhcp_data.stages.coverage.authors import COLUMNS, window_yaw_deg
from lfhcp_data.stages.coverage.document import coverage_table, headline
from lfhcp_data.stages.coverage.stream import dataset_coverage
from lfhcp_data.store import atomic
from lfhcp_data.store.tables import write_parquet


class CoverageStage(Stage[CoverageConfig]):
    """Rendered obstacles -> DCS of all 15 component subsets, the samples curve, two-obstacle coverage
    and the authors'-frame diagnostic."""

    name = COVERAGE
    upstream = (WINDOW, FILTER, RENDER)
    uses = frozenset({"workers"})

    def run(self, ctx: StageContext[CoverageConfig]) -> StageResult:
        config = ctx.config
        yaw = (
            window_yaw_deg(
                ctx.upstream_dir(WINDOW),
                ctx.upstream_dir(FILTER),
                COLUMNS[config.authors_column].window_every,
            )
            if config.authors_frame
            else None
        )
        with ctx.options.open_executor() as executor:
            render = ctx.upstream_dir(RENDER)
            doc = dataset_coverage(
                str(render), config, console=ctx.options.console, executor=executor, window_yaw_deg=yaw
            )
        atomic.write_text(ctx.out / COVERAGE_DOCUMENT, doc.model_dump_json(indent=2) + "\n")
        write_parquet(coverage_table(doc), ctx.out / COVERAGE_TABLE)
        four = doc.dcs()
        line = f"coverage: {headline(doc)}, {doc.points['kept']:,} critical obstacle-steps in bounds"
        counts: dict[str, float] = {
            "dcs": four,
            "obstacle_steps": float(doc.points["seen"]),
            "obstacle_steps_kept": float(doc.points["kept"]),
        }
        if doc.authors_grid is not None:
            counts["dcs_authors_grid"] = doc.authors_grid.subsets[0].dcs
            line += f"; authors' grid, robot frame {doc.authors_grid.subsets[0].dcs:.2f} %"
        if doc.authors_frame is not None:
            counts["dcs_authors_frame"] = doc.authors_frame.subsets[0].dcs
        if doc.pairs is not None:
            counts["dcs_pairs"] = doc.pairs.dcs
            line += f"; two-obstacle {doc.pairs.dcs:.2f} %"
        if doc.random is not None:
            counts["dcs_random"] = doc.random.subsets[0].dcs
        ctx.options.console.print(line, highlight=False, soft_wrap=True)
        return StageResult(
            rows={"subsets": len(doc.subsets), "curve_points": len(doc.curve)},
            counts=counts,
            extra={"samples_per_window": doc.samples_per_window},
        )
