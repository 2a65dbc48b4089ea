"""Stage ``coverage``: the Dataset Coverage Score (docs/method.md section 8) of a rendered dataset.

One pass over the dataset, one task per shard (or per ``sequences_per_task`` sequences): a task
reads only the obstacle arrays of its sequences (``pose``, ``obstacles``, ``obstacle_velocity``,
``obstacle_kind``, ``obstacle_radius``; never the scans), turns every critical obstacle at every one
of the 47 rendered steps into (r, theta, s, psi) and folds them, with the sequence's sample id, into
the kernel's min-sample-id grids (:mod:`lfhcp_data.kernels.coverage`). The parent merges the
grids by elementwise minimum, which depends neither on the split nor on the order, so the result is
exact, the same for any number of workers, and memory stays at one task's worth of arrays whatever
the dataset's size. Random (augmentation) obstacles go to a grid of their own and never touch the
headline; the samples-vs-coverage curve, the two-obstacle score and the authors'-frame diagnostic
(``authors``: theta and psi turned by each window's world base yaw, on every 4th accepted window,
the likeliest recipe of the paper's 62.21 %; it needs the run's window and filter stages) come
from the same pass. Only that diagnostic is shown beside the paper's numbers, and only when it is
computed the paper's way (Table I's bounds on the authors' grid, S2 >= 50).

Outputs in ``<run>/coverage/``: ``coverage.json`` (:class:`Coverage`) and ``coverage.parquet``
(one row per component subset, :data:`COVERAGE_SCHEMA`). :func:`dataset_coverage` does the same
for any dataset folder or fsspec URL (a published version or a run's render folder): the CLI's
``lfhcp-data coverage DATASET``.

Modules: ``document`` (the two output documents and the paper's numbers), ``grids`` (the grids of
a pass and one task's work, run in workers), ``stream`` (opening a dataset, the parallel pass,
the summary), ``authors`` (the diagnostic's recipe); this one holds the stage.
"""

from __future__ import annotations

from ...config.coverage import CoverageConfig
from ...layout import COVERAGE, COVERAGE_DOCUMENT, COVERAGE_TABLE, FILTER, RENDER, WINDOW
from ...store import atomic
from ...store.tables import write_parquet
from ..base import Stage, StageContext, StageResult
from .authors import window_yaw_deg
from .document import (
    COVERAGE_SCHEMA,
    PAPER_CURVE,
    PAPER_TABLE_II,
    Coverage,
    coverage_table,
    load_coverage,
)
from .grids import CoverageTask, Grids, GridSpec, task_grids
from .stream import Source, dataset_coverage, open_source, stream_grids, summarize

__all__ = [
    "COVERAGE_SCHEMA",
    "PAPER_CURVE",
    "PAPER_TABLE_II",
    "Coverage",
    "CoverageStage",
    "CoverageTask",
    "GridSpec",
    "Grids",
    "Source",
    "coverage_table",
    "dataset_coverage",
    "headline",
    "load_coverage",
    "open_source",
    "stream_grids",
    "summarize",
    "task_grids",
    "window_yaw_deg",
]


def headline(doc: Coverage) -> str:
    """One line of the DCS for a console: the robot-frame headline, what it is not, and the diagnostic
    beside the paper's 62.21 % only where it is computed the paper's way."""
    paper = PAPER_TABLE_II[tuple(doc.subsets[0].components)][0]
    line = (f"DCS {doc.dcs():.2f} % over r, theta, s, psi (robot frame, Table I grid, S2 = {doc.samples_per_window}; "
            f"the paper's {paper:.2f} % is in the authors' frame at S2 = 50)")
    frame = doc.authors_frame
    if frame is not None:
        line += f"; authors' frame (diagnostic) {frame.subsets[0].dcs:.2f} %"
        line += f" (paper {frame.subsets[0].paper:.2f} %)" if frame.comparable else f" ({frame.differs}: not comparable with the paper)"
    return line


class CoverageStage(Stage[CoverageConfig]):
    """Rendered obstacles -> DCS of all 15 component subsets, the samples curve, two-obstacle coverage
    and the authors'-frame diagnostic."""

    name = COVERAGE
    upstream = (WINDOW, FILTER, RENDER)

    def run(self, ctx: StageContext[CoverageConfig]) -> StageResult:
        config = ctx.config
        yaw = window_yaw_deg(ctx.upstream_dir(WINDOW), ctx.upstream_dir(FILTER)) if config.authors_frame else None
        with ctx.options.open_executor() as executor:
            render = ctx.upstream_dir(RENDER)
            doc = dataset_coverage(str(render), config, console=ctx.options.console, executor=executor, window_yaw_deg=yaw)
        atomic.write_text(ctx.out / COVERAGE_DOCUMENT, doc.model_dump_json(indent=2) + "\n")
        write_parquet(coverage_table(doc), ctx.out / COVERAGE_TABLE)
        four = doc.dcs()
        line = f"coverage: {headline(doc)}, {doc.points['kept']:,} critical obstacle-steps in bounds"
        counts: dict[str, float] = {"dcs": four, "obstacle_steps": float(doc.points["seen"]), "obstacle_steps_kept": float(doc.points["kept"])}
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
        return StageResult(rows={"subsets": len(doc.subsets), "curve_points": len(doc.curve)}, counts=counts,
                           extra={"samples_per_window": doc.samples_per_window})
