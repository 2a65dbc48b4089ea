"""Print the fidelity table of docs/fidelity.md from finished runs: one row per pipeline, mean ± sd over seeds.

    usage: python experiments/fidelity_table.py RUNS [--json]

RUNS holds one run folder per (pipeline, h_psi seed), as ``experiments/fidelity.sh`` makes them.
Each run is read from its own records (``pipeline.json`` and the stage manifests), never from its
folder name: the pipeline is the one the run was made with, the seed its resolved
``hallucinate.seed``. Runs of one pipeline made with the same ``--set`` overrides but for the seed
form one row; each row's overrides are listed under the table. A run whose
coverage stage has not finished is listed as unfinished and left out of the means.

Below the table: for each pair of seeds of a pipeline, how many filter verdicts differ (the
sensitivity of acceptance to h_psi's training, issue 15 part 5).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import asdict, dataclass, field
from itertools import combinations
from pathlib import Path

import pyarrow.parquet as pq

from lfhcp_data.store.run import RunDir

#: Keys of a row's figures, with the column headings and how each is printed.
COLUMNS = (
    ("accepted", "accepted windows", "{:,.0f}"),
    ("windows_sampled", "windows sampled", "{:,.0f}"),
    ("sequences", "sequences", "{:,.0f}"),
    ("dcs", "DCS, robot frame, Table I grid (%)", "{:.2f}"),
    ("authors_frame", "authors' frame, diagnostic (%)", "{:.2f}"),
    ("near_threshold", "windows within 1 % of the ratio threshold", "{:,.0f}"),
)


@dataclass
class RunFigures:
    """The figures of one finished run (None where the run's records lack them)."""

    run: str
    pipeline: str
    seed: int
    epochs: int
    overrides: tuple[str, ...]
    accepted: int | None = None
    windows_sampled: int | None = None
    sequences: int | None = None
    dcs: float | None = None
    authors_frame: float | None = None
    near_threshold: int | None = None
    finished: bool = False
    verdicts: dict[int, bool] = field(default_factory=dict, repr=False)


def read_run(run: Path) -> RunFigures:
    """The figures of ``run`` from its ``pipeline.json`` and the manifests of its complete stages."""
    store = RunDir(run)
    record = store.pipeline_record()
    if record is None:
        raise SystemExit(f"{run}: no pipeline.json; is this a run folder made by `lfhcp-data generate`?")
    hallucinate = record.config["hallucinate"]
    figures = RunFigures(
        run.name,
        record.pipeline,
        int(hallucinate["seed"]),
        int(hallucinate["phase1_epochs"]) + int(hallucinate["phase2_epochs"]),
        tuple(sorted(o for o in record.overrides if not o.startswith("hallucinate.seed="))),
    )
    if (filtered := store.manifest("filter")) is not None:
        figures.accepted = filtered.rows["accepted"]
        near = filtered.counts.get("ratio_within_1pct_of_threshold")
        figures.near_threshold = None if near is None else int(near)
        table = pq.read_table(run / "filter" / "windows.parquet", columns=["window_id", "accepted"])
        figures.verdicts = dict(
            zip(table.column("window_id").to_pylist(), table.column("accepted").to_pylist())
        )
    if (sampled := store.manifest("sample")) is not None:
        figures.windows_sampled = int(sampled.counts["windows_sampled"])
    if (rendered := store.manifest("render")) is not None:
        figures.sequences = rendered.rows["sequences"]
    if store.manifest("coverage") is not None:
        coverage = json.loads((run / "coverage" / "coverage.json").read_text())
        figures.dcs = float(coverage["subsets"][0]["dcs"])
        if coverage.get("authors_frame"):
            figures.authors_frame = float(coverage["authors_frame"]["subsets"][0]["dcs"])
        figures.finished = True
    return figures


def _cell(values: list, pattern: str) -> str:
    """Mean ± sd, then each seed's value: ``1,488 ± 112 (1,405 / 1,443 / 1,616)``."""
    if len(values) <= 1:
        return "".join(pattern.format(v) for v in values)
    each = " / ".join(pattern.format(v) for v in values)
    return f"{pattern.format(statistics.mean(values))} ± {pattern.format(statistics.stdev(values))} ({each})"


def table(runs: list[RunFigures]) -> str:
    """The markdown table of the finished runs, a row per (pipeline, overrides but the seed), the
    overrides of each row, and the verdict disagreements of each pair of seeds."""
    finished = sorted(
        (r for r in runs if r.finished), key=lambda r: (r.pipeline, r.epochs, r.overrides, r.seed)
    )
    groups: dict[tuple[str, tuple[str, ...]], list[RunFigures]] = {}
    for figures in finished:
        groups.setdefault((figures.pipeline, figures.overrides), []).append(figures)
    lines = [
        "| row | pipeline | h_psi epochs | seeds | " + " | ".join(title for _, title, _ in COLUMNS) + " |",
        "|---" * (len(COLUMNS) + 4) + "|",
    ]
    for number, members in enumerate(groups.values(), start=1):
        first = members[0]
        cells = [
            _cell([getattr(m, key) for m in members if getattr(m, key) is not None], pattern)
            for key, _, pattern in COLUMNS
        ]
        seeds = ", ".join(str(m.seed) for m in members)
        lines.append(
            f"| {number} | `{first.pipeline}` | {first.epochs:,} | {seeds} | " + " | ".join(cells) + " |"
        )
    lines.append("")
    for number, members in enumerate(groups.values(), start=1):
        overrides = " ".join(f"--set {o}" for o in members[0].overrides) or "none"
        lines.append(f"- row {number} ({', '.join(m.run for m in members)}), overrides: {overrides}")
        for a, b in combinations(members, 2):
            shared = a.verdicts.keys() & b.verdicts.keys()
            differ = sum(a.verdicts[w] != b.verdicts[w] for w in shared)
            lines.append(
                f"  - seeds {a.seed} and {b.seed}: {differ:,} of {len(shared):,} filter verdicts differ"
            )
    unfinished = [r.run for r in runs if not r.finished]
    if unfinished:
        lines.append(f"- unfinished, left out: {', '.join(sorted(unfinished))}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="folder holding one run folder per (pipeline, seed)")
    parser.add_argument("--json", action="store_true", help="print each run's figures as JSON lines instead")
    args = parser.parse_args(argv)
    if not args.runs.is_dir():
        raise SystemExit(f"{args.runs}: not a folder of runs")
    runs = [read_run(path) for path in sorted(args.runs.iterdir()) if path.is_dir() and not path.is_symlink()]
    if not runs:
        raise SystemExit(f"{args.runs}: holds no run folder")
    if args.json:
        for figures in runs:
            row = asdict(figures)
            row.pop("verdicts")
            print(json.dumps(row))
    else:
        print(table(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
