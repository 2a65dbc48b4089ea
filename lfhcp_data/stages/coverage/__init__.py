"""Stage ``coverage``: the Dataset Coverage Score (METHOD.md section 8) of a rendered dataset.

One pass over the dataset, one task per shard (or per ``sequences_per_task`` sequences): a task
reads only the obstacle arrays of its sequences (``pose``, ``obstacles``, ``obstacle_velocity``,
``obstacle_kind``, ``obstacle_radius``; never the scans), turns every critical obstacle at every one
of the 47 rendered steps into (r, theta, s, psi) and folds them, with the sequence's sample id, into
the kernel's min-sample-id grids (:mod:`lfhcp_data.kernels.coverage`). The parent merges the
grids by elementwise minimum, which depends neither on the split nor on the order, so the result is
exact, the same for any number of workers, and memory stays at one task's worth of arrays whatever
the dataset's size. Random (augmentation) obstacles go to a grid of their own and never touch the
headline; the samples-vs-coverage curve and the two-obstacle score come from the same pass.

Outputs in ``<run>/coverage/``: ``coverage.json`` (:class:`Coverage`) and ``coverage.parquet``
(one row per component subset, :data:`COVERAGE_SCHEMA`). :func:`dataset_coverage` does the same
for any dataset folder or fsspec URL (a published version or a run's render folder): the CLI's
``lfhcp-data coverage DATASET``.

Modules: ``document`` (the two output documents and the paper's numbers), ``grids`` (the grids of
a pass and one task's work, run in workers), ``stream`` (opening a dataset, the parallel pass,
the summary); this one holds the stage.
"""

from __future__ import annotations

from ...config.coverage import CoverageConfig
from ...store import atomic
from ...store.location import storage_options_of
from ...store.tables import write_parquet
from ..base import Stage, StageContext, StageResult
from .document import (
    COVERAGE_FILE,
    COVERAGE_SCHEMA,
    COVERAGE_TABLE_FILE,
    PAPER_CURVE,
    PAPER_TABLE_II,
    Coverage,
    coverage_table,
    load_coverage,
)
from .grids import CoverageTask, Grids, GridSpec, task_grids
from .stream import Source, dataset_coverage, open_source, stream_grids, summarize

__all__ = [
    "COVERAGE_FILE",
    "COVERAGE_SCHEMA",
    "COVERAGE_TABLE_FILE",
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
    "load_coverage",
    "open_source",
    "stream_grids",
    "summarize",
    "task_grids",
]


class CoverageStage(Stage):
    """Rendered obstacles -> DCS of all 15 component subsets, the samples curve and two-obstacle coverage."""

    name = "coverage"
    code_version = "1"
    upstream = ("render",)

    def run(self, ctx: StageContext) -> StageResult:
        config: CoverageConfig = ctx.config  # type: ignore[assignment]
        with ctx.options.open_executor() as executor:
            render = ctx.upstream_dir("render")
            doc = dataset_coverage(str(render), config, storage_options_of(render), console=ctx.options.console, executor=executor)
        atomic.write_text(ctx.out / COVERAGE_FILE, doc.model_dump_json(indent=2) + "\n")
        write_parquet(coverage_table(doc), ctx.out / COVERAGE_TABLE_FILE)
        four = doc.dcs()
        line = f"coverage: DCS {four:.2f} % over r, theta, s, psi (paper 62.21 %), {doc.points['kept']:,} critical obstacle-steps in bounds"
        counts: dict[str, float] = {"dcs": four, "obstacle_steps": float(doc.points["seen"]), "obstacle_steps_kept": float(doc.points["kept"])}
        if doc.authors_grid is not None:
            counts["dcs_authors_grid"] = doc.authors_grid.subsets[0].dcs
            line += f"; authors' grid {doc.authors_grid.subsets[0].dcs:.2f} %"
        if doc.pairs is not None:
            counts["dcs_pairs"] = doc.pairs.dcs
            line += f"; two-obstacle {doc.pairs.dcs:.2f} %"
        if doc.random is not None:
            counts["dcs_random"] = doc.random.subsets[0].dcs
        ctx.options.console.print(line)
        return StageResult(rows={"subsets": len(doc.subsets), "curve_points": len(doc.curve)}, counts=counts,
                           extra={"samples_per_window": doc.samples_per_window})
