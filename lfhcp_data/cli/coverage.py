"""``coverage``: the Dataset Coverage Score as the paper's Table II, of a run or of any dataset.

``lfhcp-data coverage --run DIR`` runs stage ``coverage`` (skipped when complete) and prints its
result; ``lfhcp-data coverage DATASET`` scores a published version or a render folder (path or
fsspec URL) without writing any run; ``--against OTHER`` adds a second dataset side by side. Both
use the pipeline's ``[coverage]`` table (``--pipeline``, ``--set coverage.pairs=false``; by default
the run's recorded pipeline, else quick).
"""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from lfhcp_data.cli.options import (
    Cluster,
    JsonOpt,
    PipelineChoice,
    RunStore,
    Wait,
    Workers,
    command,
    console,
    run_options,
)
from lfhcp_data.config.run_pipeline import RunPipeline
from lfhcp_data.layout import COVERAGE, COVERAGE_DOCUMENT, RENDER
from lfhcp_data.stages.coverage.document import Coverage, headline, load_coverage
from lfhcp_data.stages.coverage.stream import dataset_coverage
from lfhcp_data.stages.runner import run_stages

app = typer.Typer()

DatasetArg = Annotated[
    str | None,
    typer.Argument(
        help="A dataset: a published version or a run's render folder, path or fsspec URL. Without it: the run's stage 'coverage'.",
        show_default=False,
    ),
]
AgainstOpt = Annotated[
    str | None, typer.Option("--against", help="A second dataset (folder or URL), printed side by side.")
]
SECTION_ENDS = (0, 4, 10)  # Table II's rules: after 4, 3 and 2 components


@app.command(name="coverage")
@command
def coverage(
    dataset: DatasetArg = None,
    *,
    against: AgainstOpt = None,
    store: RunStore,
    choice: PipelineChoice,
    wait: Wait,
    workers: Workers,
    cluster: Cluster,
    as_json: JsonOpt = False,
) -> None:
    """Dataset Coverage Score of all 15 component subsets (paper Table II), of DATASET or of the run."""
    run = store.run_dir()
    others = [url for url in (dataset, against) if url is not None]
    store.configure(*others)
    options = run_options(wait, workers, cluster)
    scored: list[tuple[str, Coverage]] = []
    with options.pool:  # one executor (one Dask cluster) for the run's coverage and the datasets'
        if dataset is None:
            pipeline = choice.resolve(run).pipeline
            run_stages(run, pipeline.config, options, [COVERAGE], record=RunPipeline.of(pipeline))
            scored.append(
                (str(run.stage_dir(RENDER)), load_coverage(run.stage_dir(COVERAGE) / COVERAGE_DOCUMENT))
            )
        if others:
            config = choice.resolve(run, announce=False).pipeline.config.coverage
            with options.open_executor() as pool:
                scored += [
                    (url, dataset_coverage(url, config, console=console, executor=pool)) for url in others
                ]
    if as_json:
        typer.echo(
            json.dumps(
                [{"dataset": url, "coverage": doc.model_dump(mode="json")} for url, doc in scored], indent=2
            )
        )
        return
    print_coverage(Console(), scored)


def print_coverage(out: Console, scored: list[tuple[str, Coverage]]) -> None:
    """Table II for one dataset (with the authors'-grid and paper columns) or two side by side, then the curve."""
    labels = [chr(ord("A") + i) for i in range(len(scored))]
    for label, (url, doc) in zip(labels, scored):
        out.print(
            f"{label}: {url}  ({doc.sequences:,} sequences, S2 = {doc.samples_per_window}, "
            f"{doc.points['kept']:,} of {doc.points['seen']:,} critical obstacle-steps in bounds)",
            highlight=False,
            soft_wrap=True,
        )
    out.print(subset_table(labels, [doc for _, doc in scored]))
    out.print(curve_table(labels, [doc for _, doc in scored]))
    for label, (_, doc) in zip(labels, scored):
        notes = [headline(doc)]
        if doc.authors_frame is None and doc.authors_frame_unavailable is not None:
            notes.append(f"authors' frame diagnostic not computed: {doc.authors_frame_unavailable}")
        if doc.pairs is not None:
            notes.append(f"two nearest obstacles (r1, theta1, r2, theta2) {doc.pairs.dcs:.2f} %")
        if doc.random is not None:
            notes.append(f"random obstacles alone (not in the headline) {doc.random.subsets[0].dcs:.2f} %")
        out.print(f"{label}: " + "; ".join(notes), highlight=False, soft_wrap=True)


def subset_table(labels: list[str], docs: list[Coverage]) -> Table:
    """DCS (%) per subset in Table II order: the datasets' columns, then a difference, or (one dataset) the
    authors'-grid and authors'-frame columns, with the paper's beside the latter only when it was computed
    the paper's way."""
    table = Table(title="Dataset Coverage Score (%), critical obstacles")
    table.add_column("components")
    for label in labels:
        table.add_column(label, justify="right")
    one = len(docs) == 1
    extra = docs[0].comparison_columns() if one else []
    if len(docs) == 2:
        table.add_column(f"{labels[1]} - {labels[0]}", justify="right")
    for title, _ in extra:
        table.add_column(title, justify="right")
    for i, subset in enumerate(docs[0].subsets):
        row = [", ".join(subset.components)] + [f"{doc.subsets[i].dcs:.2f}" for doc in docs]
        if len(docs) == 2:
            row.append(f"{docs[1].subsets[i].dcs - docs[0].subsets[i].dcs:+.2f}")
        row += [_percent(values[i]) for _, values in extra]
        table.add_row(*row, end_section=i in SECTION_ENDS)
    return table


def _percent(value: float | None) -> str:
    return "" if value is None else f"{value:.2f}"


def curve_table(labels: list[str], docs: list[Coverage]) -> Table:
    """DCS over all four components against S (sample ids below S), one column per dataset."""
    table = Table(title="DCS (%) against samples per window")
    table.add_column("samples S", justify="right")
    for label in labels:
        table.add_column(label, justify="right")
    values = [{p.samples: p.dcs for p in doc.curve} for doc in docs]
    for s in sorted(set().union(*values)):
        table.add_row(str(s), *(f"{v[s]:.2f}" if s in v else "" for v in values))
    return table
