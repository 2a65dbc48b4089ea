"""``coverage``: the Dataset Coverage Score as the paper's Table II, of a run or of any dataset.

``lfhcp-data coverage --run DIR`` runs stage ``coverage`` (skipped when complete) and prints its
result; ``lfhcp-data coverage DATASET`` scores a published version or a render folder (path or
fsspec URL) without writing any run; ``--against OTHER`` adds a second dataset side by side, each
labelled with its hallucination method (``dataset.json`` ``config.hallucinate.method``, or a render
folder's run's, lfh-cp when absent), their curves also against the sequences scored, so datasets of
other S2 (LfH-CP's 50 samples per window, Dyna-LfLH's 1) compare per sequence; ``--report FILE``
writes the tables and both curves on one figure as a self-contained HTML page. Both use the
pipeline's ``[coverage]`` table (``--pipeline``, ``--set coverage.pairs=false``; by default the
run's recorded pipeline, else quick).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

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
from lfhcp_data.dataset.folder import DatasetFolder
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.layout import COVERAGE, COVERAGE_DOCUMENT, DATASET_JSON, RENDER
from lfhcp_data.report import html
from lfhcp_data.report.coverage import SEQUENCES_AXIS, dcs_curve_png
from lfhcp_data.stages.coverage.document import Coverage, headline, load_coverage
from lfhcp_data.stages.coverage.stream import dataset_coverage
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store import atomic
from lfhcp_data.store.location import is_remote
from lfhcp_data.store.run import RunDir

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
ReportOpt = Annotated[
    str | None,
    typer.Option(
        "--report",
        help="Also write the tables and the datasets' curves (DCS against sequences, one figure) to this HTML file.",
    ),
]
SECTION_ENDS = (0, 4, 10)  # Table II's rules: after 4, 3 and 2 components
LFH_CP = "lfh-cp"  # the method of a dataset whose configuration names none


@dataclass(frozen=True)
class Scored:
    """One dataset's coverage: where it is, its hallucination method and its document."""

    url: str
    method: str
    doc: Coverage


def configured_method(config: Mapping[str, Any]) -> str:
    """The hallucination method of a resolved configuration (``hallucinate.method``, lfh-cp when absent)."""
    return str(dict(config.get("hallucinate") or {}).get("method", LFH_CP))


def dataset_method(url: str) -> str:
    """The method a dataset was made with: its ``dataset.json``'s configuration, else (a run's render
    folder on this disk) its run's ``pipeline.json``; lfh-cp when neither names one."""
    folder = DatasetFolder(url)
    if folder.exists(DATASET_JSON):
        return configured_method(open_dataset(url).info.config)
    root = folder.root
    if (
        not is_remote(root)
        and root.name == RENDER
        and (record := RunDir(root.parent).pipeline_record()) is not None
    ):
        return configured_method(record.config)
    return LFH_CP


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
    report: ReportOpt = None,
) -> None:
    """Dataset Coverage Score of all 15 component subsets (paper Table II), of DATASET or of the run."""
    run = store.run_dir()
    others = [url for url in (dataset, against) if url is not None]
    store.configure(*others)
    options = run_options(wait, workers, cluster)
    scored: list[Scored] = []
    with options.pool:  # one executor (one Dask cluster) for the run's coverage and the datasets'
        if dataset is None:
            pipeline = choice.resolve(run).pipeline
            run_stages(run, pipeline.config, options, [COVERAGE], record=RunPipeline.of(pipeline))
            scored.append(
                Scored(
                    str(run.stage_dir(RENDER)),
                    configured_method(pipeline.config.model_dump(mode="json")),
                    load_coverage(run.stage_dir(COVERAGE) / COVERAGE_DOCUMENT),
                )
            )
        if others:
            config = choice.resolve(run, announce=False).pipeline.config.coverage
            with options.open_executor() as pool:
                scored += [
                    Scored(
                        url,
                        dataset_method(url),
                        dataset_coverage(url, config, console=console, executor=pool),
                    )
                    for url in others
                ]
    if report is not None:
        atomic.write_text(Path(report), coverage_page(scored))
    if as_json:
        typer.echo(
            json.dumps(
                [
                    {"dataset": s.url, "method": s.method, "coverage": s.doc.model_dump(mode="json")}
                    for s in scored
                ],
                indent=2,
            )
        )
        return
    print_coverage(Console(), scored)
    if report is not None:
        console.print(f"report: {report}", highlight=False, soft_wrap=True)


def print_coverage(out: Console, scored: list[Scored]) -> None:
    """Table II for one dataset (with the authors'-grid and paper columns) or two side by side, then the curve."""
    labels = [chr(ord("A") + i) for i in range(len(scored))]
    for label, one in zip(labels, scored):
        doc = one.doc
        out.print(
            f"{label}: {one.url}  ({one.method}; {doc.sequences:,} sequences, S2 = {doc.samples_per_window}, "
            f"{doc.points['kept']:,} of {doc.points['seen']:,} critical obstacle-steps in bounds)",
            highlight=False,
            soft_wrap=True,
        )
    docs = [one.doc for one in scored]
    out.print(subset_table(labels, docs))
    out.print(curve_table([f"{label} ({one.method})" for label, one in zip(labels, scored)], docs))
    for label, doc in zip(labels, docs):
        notes = [headline(doc)]
        if doc.authors_frame is None and doc.authors_frame_unavailable is not None:
            notes.append(f"authors' frame diagnostic not computed: {doc.authors_frame_unavailable}")
        if doc.pairs is not None:
            notes.append(f"two nearest obstacles (r1, theta1, r2, theta2) {doc.pairs.dcs:.2f} %")
        if doc.approach is not None:
            notes.append(
                f"approach (r, theta, closing speed of closing critical obstacles) {doc.approach.dcs:.2f} %"
            )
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
    """DCS over all four components against S (sample ids below S), one column per dataset, each value
    with the sequences it scores (in parentheses) where the document has them."""
    table = Table(title="DCS (%) against samples per window (sequences scored)")
    table.add_column("samples S", justify="right")
    for label in labels:
        table.add_column(label, justify="right")
    values = [
        {
            p.samples: f"{p.dcs:.2f}"
            + ("" if doc.curve_sequences is None else f" ({doc.curve_sequences[i]:,})")
            for i, p in enumerate(doc.curve)
        }
        for doc in docs
    ]
    for s in sorted(set().union(*values)):
        table.add_row(str(s), *(v.get(s, "") for v in values))
    return table


def coverage_page(scored: list[Scored], dpi: int = 110) -> str:
    """A self-contained HTML page: each dataset (its method, sequences and S2), Table II's subsets side by
    side, and every dataset's curve on one figure against the sequences it scores."""
    labels = [f"{chr(ord('A') + i)} ({one.method})" for i, one in enumerate(scored)]
    datasets = html.table(
        ["dataset", "method", "sequences", "S2", "DCS, r, theta, s, psi (%)"],
        [
            [
                label.split(" ")[0],
                one.method,
                f"{one.doc.sequences:,}",
                one.doc.samples_per_window,
                f"{one.doc.dcs():.2f}",
            ]
            for label, one in zip(labels, scored)
        ],
        numeric=(2, 3, 4),
    )
    urls = "".join(html.paragraph(f"{label}: {one.url}") for label, one in zip(labels, scored))
    subsets = html.table(
        ["components", *labels],
        [
            [", ".join(subset.components), *(f"{one.doc.subsets[i].dcs:.2f}" for one in scored)]
            for i, subset in enumerate(scored[0].doc.subsets)
        ],
        numeric=range(1, len(labels) + 1),
        rules=(1, 5, 11),
    )
    curves = {label: one.doc.sequence_curve() for label, one in zip(labels, scored)}
    figure = html.figure(
        dcs_curve_png(curves, dpi, SEQUENCES_AXIS),
        "DCS over r, theta, s, psi (robot frame, Table I grid) of each dataset against the sequences it scores: "
        "the sequences of sample id below S, for each S of the curve (one pass, no regeneration).",
        "DCS against sequences",
    )
    sections = [
        html.Section("datasets", "Datasets", datasets + urls),
        html.Section("coverage", "Dataset Coverage Score per component subset", subsets),
        html.Section("curves", "DCS against sequences", figure),
    ]
    return html.page("Dataset coverage compared", " against ".join(labels), sections)
