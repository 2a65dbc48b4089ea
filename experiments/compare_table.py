"""Print the LfH-CP against Dyna-LfLH tables of docs/fidelity.md from a finished ``experiments/compare.sh`` OUT.

    usage: python experiments/compare_table.py OUT [--json]

OUT holds ``runs/`` (one run per pipeline and h_psi seed), ``planners/`` (train-planner folders) and
``evaluation/summary.json`` (one ``lfhcp-data evaluate`` of every planner and the baselines). Every
figure is read from the records, never from folder names: a run's method is its ``pipeline.json``
``config.hallucinate.method`` (lfh-cp when absent) and its h_psi seed ``config.hallucinate.seed``; a
planner's dataset is the first of its ``config.json`` ``datasets``, a run's render folder.

Two tables. Closed loop: per row of the evaluation (a seed group, the learned planners that differ only
by training seed, as ``evaluate`` aggregates them, ``summary.json`` ``seed_groups``; a learned planner
in no group; each baseline) and tier, success, collision and timeout with their Wilson 95 % intervals
(pooled over a group's seeds), the seeds' success mean ± sd and each seed's, and, on the ``all`` row,
the paper's success of that method (30.83 % LfH-CP, 22.5 % Dyna-LfLH, 120 trials). Coverage: per
method, the DCS over r, theta, s, psi in the robot frame on Table I's grid and the authors'-frame
diagnostic (each as its ``coverage.authors_column`` scores it), mean ± sd over h_psi seeds and each
seed's, beside the paper's Table II number of that method.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

#: The paper's closed-loop success of each method (section VI, 120 trials) and its Table II DCS.
PAPER_SUCCESS = {"lfh-cp": 30.83, "dyna-lflh": 22.5}
PAPER_DCS = {"lfh-cp": 62.21, "dyna-lflh": 11.05}
OUTCOMES = ("success", "collision", "timeout")


@dataclass
class RunCoverage:
    """One run's method, h_psi seed and DCS (None where its coverage stage has not finished)."""

    run: str
    method: str
    seed: int
    sequences: int | None = None
    dcs: float | None = None
    authors_frame: float | None = None
    authors_column: str | None = None
    #: every subset (components joined by ", ") -> DCS, robot frame and authors' frame; the paper's
    #: column for this method beside the authors' frame
    subsets: dict[str, float] | None = None
    authors_subsets: dict[str, float] | None = None
    paper_subsets: dict[str, float | None] | None = None


def read_json(path: Path) -> Any:
    """A JSON file, or SystemExit naming it."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise SystemExit(f"{path}: missing; has experiments/compare.sh finished?") from None
    except json.JSONDecodeError as exc:
        raise SystemExit(f"{path}: not JSON ({exc})") from None


def read_run(run: Path) -> RunCoverage:
    """The method, seed and DCS of ``run`` from its ``pipeline.json`` and ``coverage/coverage.json``."""
    record = read_json(run / "pipeline.json")
    hallucinate = record["config"]["hallucinate"]
    figures = RunCoverage(run.name, hallucinate.get("method", "lfh-cp"), int(hallucinate["seed"]))
    coverage_file = run / "coverage" / "coverage.json"
    if coverage_file.is_file():
        coverage = read_json(coverage_file)
        figures.sequences = int(coverage["sequences"])
        figures.dcs = float(coverage["subsets"][0]["dcs"])
        figures.subsets = {_subset(row): float(row["dcs"]) for row in coverage["subsets"]}
        if frame := coverage.get("authors_frame"):
            figures.authors_frame = float(frame["subsets"][0]["dcs"])
            figures.authors_column = frame.get("column", "lfh-cp")
            paper_key = "paper_dyna_lflh" if figures.authors_column == "dyna-lflh" else "paper"
            figures.authors_subsets = {_subset(row): float(row["dcs"]) for row in frame["subsets"]}
            figures.paper_subsets = {_subset(row): row.get(paper_key) for row in frame["subsets"]}
    return figures


def _subset(row: dict[str, Any]) -> str:
    """A subset's name: its components, ``r, theta, s, psi``."""
    return ", ".join(row["components"])


def planner_run(planner: str, base: Path) -> Path | None:
    """The run whose render folder ``planner`` (a folder, as named on evaluate's command line, relative
    to ``base``) was trained on first, None when it names no such folder."""
    config = (base / planner) / "config.json"
    if not config.is_file():
        return None
    datasets = read_json(config).get("datasets", [])
    if not datasets:
        return None
    render = Path(datasets[0]["url"])
    render = render if render.is_absolute() else base / render
    return render.parent if render.name == "render" and (render.parent / "pipeline.json").is_file() else None


def _percent(rate: dict[str, float]) -> str:
    """``25.0 % [10.2, 49.5]``: a summary.json rate with its interval, in percent."""
    return f"{100 * rate['rate']:.1f} % [{100 * rate['low']:.1f}, {100 * rate['high']:.1f}]"


def _spread(values: list[float], pattern: str = "{:.2f}") -> str:
    """Mean ± sd, then each value: ``45.02 ± 6.15 (50.64 / 38.44 / 45.99)``; one value alone."""
    if not values:
        return ""
    if len(values) == 1:
        return pattern.format(values[0])
    each = " / ".join(pattern.format(v) for v in values)
    return f"{pattern.format(statistics.mean(values))} ± {pattern.format(statistics.stdev(values))} ({each})"


def closed_loop_table(summary: dict[str, Any], methods: dict[str, RunCoverage]) -> list[str]:
    """The closed-loop markdown rows: seed groups, then learned planners in no group, then baselines.

    methods: a learned planner's name (as in the summary) -> the run it was trained on."""
    lines = [
        "| planner | method | h_psi seed | training seeds | tier | episodes | success | collision | timeout "
        "| success over training seeds (%) | paper success |",
        "|---" * 11 + "|",
    ]
    grouped = set()

    def dataset_of(planners: list[str]) -> tuple[str, str]:
        runs = {methods[p].run: methods[p] for p in planners if p in methods}
        if len(runs) != 1:
            return "?", "?"
        (run,) = runs.values()
        return run.method, str(run.seed)

    def add(label: str, method: str, seed: str, seeds: str, groups: list[dict[str, Any]], spread) -> None:
        for tier in groups:
            paper = PAPER_SUCCESS.get(method) if tier["group"] == "all" else None
            lines.append(
                f"| {label} | {method} | {seed} | {seeds} | {tier['group']} | {tier['episodes']:,} | "
                + " | ".join(_percent(tier[o]) for o in OUTCOMES)
                + f" | {spread(tier)} | {'' if paper is None else f'{paper:.2f} %'} |"
            )

    for group in summary.get("seed_groups", []):
        grouped.update(group["planners"])
        method, seed = dataset_of(group["planners"])
        add(
            f"`{group['label']}`",
            method,
            seed,
            ", ".join(str(s) for s in group["seeds"]),
            group["groups"],
            lambda tier: _spread([100 * r for r in tier["seed_success"]], "{:.1f}"),
        )
    for planner in summary["planners"]:
        if planner["kind"] != "learned" or planner["planner"] in grouped:
            continue
        method, seed = dataset_of([planner["planner"]])
        training = planner.get("training_seed")
        add(
            f"`{planner['planner']}`",
            method,
            seed,
            "" if training is None else str(training),
            planner["groups"],
            lambda tier: "",
        )
    for planner in summary["planners"]:
        if planner["kind"] == "learned":
            continue
        label = planner["planner"] + (" (privileged)" if planner.get("privileged") else "")
        add(label, "baseline", "", "", planner["groups"], lambda tier: "")
    return lines


def coverage_table(runs: list[RunCoverage]) -> list[str]:
    """The coverage markdown rows, one per method: robot frame and authors' frame over h_psi seeds."""
    lines = [
        "| method | h_psi seeds | sequences | DCS, robot frame, Table I grid (%) | authors' frame, diagnostic (%) "
        "| its settings | paper Table II (%) |",
        "|---" * 7 + "|",
    ]
    by_method: dict[str, list[RunCoverage]] = {}
    for run in sorted(runs, key=lambda r: (r.method, r.seed)):
        if run.dcs is not None:
            by_method.setdefault(run.method, []).append(run)
    for method, members in by_method.items():
        frames = [m.authors_frame for m in members if m.authors_frame is not None]
        columns = sorted({m.authors_column for m in members if m.authors_column is not None})
        paper = PAPER_DCS.get(method)
        lines.append(
            f"| {method} | {', '.join(str(m.seed) for m in members)} | "
            f"{_spread([float(m.sequences or 0) for m in members], '{:,.0f}')} | "
            f"{_spread([m.dcs for m in members if m.dcs is not None])} | {_spread(frames)} | "
            f"{', '.join(columns)} | {'' if paper is None else f'{paper:.2f}'} |"
        )
    unfinished = [r.run for r in runs if r.dcs is None]
    if unfinished:
        lines += ["", f"- coverage unfinished, left out: {', '.join(sorted(unfinished))}"]
    return lines


def subsets_table(runs: list[RunCoverage]) -> list[str]:
    """Table II's 15 subsets, one row each: per method the robot frame and the authors' frame, mean ±
    sd over its h_psi seeds, and the paper's column beside each method's authors' frame."""
    by_method: dict[str, list[RunCoverage]] = {}
    for run in sorted(runs, key=lambda r: (r.method, r.seed)):
        if run.subsets is not None:
            by_method.setdefault(run.method, []).append(run)
    if not by_method:
        return []
    head = ["components"]
    for method, members in by_method.items():
        seeds = ", ".join(str(m.seed) for m in members)
        head += [f"{method} robot frame (seeds {seeds})", f"{method} authors' frame", f"paper {method}"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]

    def mean_sd(values: list[float]) -> str:
        if not values:
            return ""
        if len(values) == 1:
            return f"{values[0]:.2f}"
        return f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f}"

    first = next(iter(by_method.values()))[0].subsets or {}
    for subset in first:
        cells = [subset]
        for members in by_method.values():
            paper = next((m.paper_subsets[subset] for m in members if m.paper_subsets), None)
            cells += [
                mean_sd([m.subsets[subset] for m in members if m.subsets]),
                mean_sd([m.authors_subsets[subset] for m in members if m.authors_subsets]),
                "" if paper is None else f"{paper:.2f}",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def tables(out: Path, base: Path) -> str:
    """Both markdown tables of a compare.sh OUT (planner names resolved against ``base``, the folder
    compare.sh ran in)."""
    summary = read_json(out / "evaluation" / "summary.json")
    runs_dir = out / "runs"
    paths = sorted(p for p in runs_dir.iterdir() if p.is_dir()) if runs_dir.is_dir() else []
    runs = {p.resolve(): read_run(p) for p in paths}
    methods: dict[str, RunCoverage] = {}
    for planner in summary["planners"]:
        if planner["kind"] == "learned" and (run := planner_run(planner["planner"], base)) is not None:
            found = runs.get(run.resolve())
            methods[planner["planner"]] = found if found is not None else read_run(run)
    worlds = f"{summary['worlds']} worlds x {summary['trials']} trials, seed {summary['seed']} ({summary['worlds_source']})"
    return "\n".join(
        [
            f"Closed loop: {worlds}; {summary['intervals']}.",
            "",
            *closed_loop_table(summary, methods),
            "",
            "Coverage of each method's datasets (critical obstacles).",
            "",
            *coverage_table(list(runs.values())),
            "",
            "Table II's subsets, mean ± sd over h_psi seeds (%).",
            "",
            *subsets_table(list(runs.values())),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the OUT folder of experiments/compare.sh")
    parser.add_argument(
        "--base",
        type=Path,
        default=Path.cwd(),
        help="the folder compare.sh ran in, against which relative planner names resolve (default: here)",
    )
    parser.add_argument("--json", action="store_true", help="print each run's coverage figures as JSON lines")
    args = parser.parse_args(argv)
    if not args.out.is_dir():
        raise SystemExit(f"{args.out}: not a folder")
    if args.json:
        for path in sorted((args.out / "runs").iterdir()):
            if path.is_dir():
                print(json.dumps(asdict(read_run(path))))
    else:
        print(tables(args.out, args.base))
    return 0


if __name__ == "__main__":
    sys.exit(main())
