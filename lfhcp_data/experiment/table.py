"""The experiment's table: per variant, closed-loop outcomes per tier over the training seeds, its
coverage measures and its cost; the baselines beside; the rank correlation of success with each measure.

Pure functions of the evaluations' summaries and the datasets' coverage documents (no I/O), so a
table is checked against hand-made inputs. Rates carry the evaluation's Wilson 95 % intervals,
pooled over every seed's episodes, and the mean +- sample standard deviation of the seeds' rates.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field
from scipy.stats import spearmanr

from lfhcp_data.config.base import StrictModel
from lfhcp_data.errors import StageError
from lfhcp_data.evaluate.summary import ALL, EvaluationSummary, GroupSummary, PlannerSummary, Rate, SeedTier
from lfhcp_data.stages.coverage.document import Coverage

TABLE_FORMAT = "lfhcp-experiment/1"


@dataclass(frozen=True)
class Measure:
    """A coverage measure the table reports and correlates with success: its label and how to read
    it from a dataset's coverage document (None where the document lacks it)."""

    label: str
    read: Callable[[Coverage], float | None]


#: Every measure, by column name. A new one is added here and appears in the table, the figure and
#: the correlations.
MEASURES: dict[str, Measure] = {
    "dcs": Measure("four-way DCS %", lambda doc: doc.dcs()),
    "pair_dcs": Measure("two-obstacle DCS %", lambda doc: None if doc.pairs is None else doc.pairs.dcs),
    "approach_dcs": Measure(
        "approach coverage %", lambda doc: None if doc.approach is None else doc.approach.dcs
    ),
    "sequences": Measure("sequences", lambda doc: float(doc.sequences)),
}


class VariantRow(StrictModel):
    """One dataset variant: what it changes, its coverage, its planners' outcomes and its cost."""

    name: str
    description: str
    overrides: list[str] = Field(description="The variant's own stage.key=value overrides.")
    measures: dict[str, float | None] = Field(description="Each coverage measure of MEASURES.")
    tiers: list[SeedTier] = Field(description="Per tier in the worlds' order, then 'all'.")
    seeds: list[int]
    dataset_s: float = Field(
        ge=0, description="Wall time of every stage of the dataset, shared ones included (s)."
    )
    own_s: float = Field(ge=0, description="Wall time of the stages this variant did not share (s).")
    shared_stages: list[str] = Field(
        description="Stages taken from another variant's run (same fingerprint)."
    )
    planner_s: float = Field(ge=0, description="Wall time of training its planners, every seed (s).")


class BaselineRow(StrictModel):
    """A baseline planner on the same worlds (no seeds: mean is its rate, sd absent)."""

    planner: str
    tiers: list[SeedTier]


class Correlation(StrictModel):
    """Spearman's rank correlation of the variants' mean success ('all') with one measure."""

    measure: str
    rho: float | None = Field(description="Absent below three variants or where a column is constant.")
    variants: int


class ExperimentTable(StrictModel):
    """``table.json``: the whole experiment's result."""

    format: str = TABLE_FORMAT
    description: str
    worlds: str
    trials: int
    seeds: list[int]
    variants: list[VariantRow]
    baselines: list[BaselineRow]
    correlations: list[Correlation]


@dataclass(frozen=True)
class VariantResult:
    """What the table reads of one variant: its coverage, its seed group and its costs."""

    name: str
    description: str
    overrides: tuple[str, ...]
    coverage: Coverage
    evaluation: EvaluationSummary  # of the variant's planners alone, one per training seed
    dataset_s: float
    own_s: float
    shared_stages: tuple[str, ...]
    planner_s: float


def experiment_table(
    description: str,
    worlds: str,
    trials: int,
    results: Sequence[VariantResult],
    baselines: Sequence[PlannerSummary],
) -> ExperimentTable:
    """The table of ``results`` (one per variant, in the spec's order) and ``baselines``."""
    rows = [
        VariantRow(
            name=r.name,
            description=r.description,
            overrides=list(r.overrides),
            measures={key: m.read(r.coverage) for key, m in MEASURES.items()},
            tiers=seed_tiers(r.name, r.evaluation),
            seeds=[p.training_seed if p.training_seed is not None else -1 for p in r.evaluation.planners],
            dataset_s=r.dataset_s,
            own_s=r.own_s,
            shared_stages=list(r.shared_stages),
            planner_s=r.planner_s,
        )
        for r in results
    ]
    baseline_rows = [BaselineRow(planner=b.planner, tiers=[_single(g) for g in b.groups]) for b in baselines]
    seeds = sorted({s for r in rows for s in r.seeds})
    return ExperimentTable(
        description=description,
        worlds=worlds,
        trials=trials,
        seeds=seeds,
        variants=rows,
        baselines=baseline_rows,
        correlations=[correlation(rows, key) for key in MEASURES],
    )


def seed_tiers(name: str, evaluation: EvaluationSummary) -> list[SeedTier]:
    """A variant's tiers from the evaluation of its planners: the seed group they form, or the one
    planner's rates when there is one seed. Planners that are not one seed group are an error."""
    if len(evaluation.planners) == 1:
        return [_single(g) for g in evaluation.planners[0].groups]
    groups = evaluation.seed_groups
    if len(groups) != 1 or len(groups[0].planners) != len(evaluation.planners):
        raise StageError(
            f"variant {name}: its {len(evaluation.planners)} planners are not one training differing only by seed. "
            "Fix: give the variant's planners one schedule (the spec's [planner]) and distinct seeds"
        )
    return list(groups[0].groups)


def _single(g: GroupSummary) -> SeedTier:
    """One planner's tier: its rates, its success as the mean of one seed."""
    return SeedTier(
        group=g.group,
        episodes=g.episodes,
        success=g.success,
        collision=g.collision,
        timeout=g.timeout,
        mean=g.success.rate,
        sd=None,
        seed_success=[g.success.rate],
    )


def overall(row: VariantRow | BaselineRow) -> SeedTier:
    """The row's outcome over every tier."""
    return next(t for t in row.tiers if t.group == ALL)


def correlation(rows: Sequence[VariantRow], measure: str) -> Correlation:
    """Spearman's rho between the rows' mean success over every tier and ``measure`` (rows lacking it
    are left out; average ranks for ties)."""
    pairs = [(overall(r).mean, r.measures[measure]) for r in rows if r.measures.get(measure) is not None]
    rho = None
    if len(pairs) >= 3:
        success, values = np.array(pairs, dtype=float).T
        if np.ptp(success) > 0 and np.ptp(values) > 0:
            rho = float(spearmanr(success, values).statistic)
    return Correlation(
        measure=measure, rho=None if rho is None or math.isnan(rho) else rho, variants=len(pairs)
    )


def _pct(rate: Rate) -> str:
    return f"{100 * rate.rate:.1f} [{100 * rate.low:.0f}, {100 * rate.high:.0f}]"


def _spread(t: SeedTier) -> str:
    return f"{100 * t.mean:.1f}" + ("" if t.sd is None else f" ± {100 * t.sd:.1f}")


def _measure(value: float | None, key: str) -> str:
    if value is None:
        return "–"
    return f"{value:,.0f}" if key == "sequences" else f"{value:.2f}"


def markdown(table: ExperimentTable) -> str:
    """The table as Markdown: outcomes (success per tier with intervals, the seeds' mean ± sd,
    collision and timeout over every tier), then coverage and cost, then the correlations."""
    tiers = [t.group for t in (table.variants[0].tiers if table.variants else [])]
    head = ["variant", *(f"success % {t}" for t in tiers), "mean ± sd", "collision %", "timeout %"]
    lines = [
        f"Closed loop: {table.worlds} worlds x {table.trials} trials, training seeds "
        f"{', '.join(map(str, table.seeds))}; rates pooled over the seeds with 95 % Wilson intervals.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    rows: list[VariantRow | BaselineRow] = [*table.variants, *table.baselines]
    for row in rows:
        name = row.name if isinstance(row, VariantRow) else f"{row.planner} (baseline)"
        by_tier = {t.group: t for t in row.tiers}
        everything = overall(row)
        cells = [
            name,
            *(_pct(by_tier[t].success) if t in by_tier else "–" for t in tiers),
            _spread(everything) if isinstance(row, VariantRow) else "–",
            _pct(everything.collision),
            _pct(everything.timeout),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    head = ["variant", "overrides", *(m.label for m in MEASURES.values()), "dataset s (own)", "planners s"]
    lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v in table.variants:
        cells = [
            v.name,
            " ".join(f"`{o}`" for o in v.overrides) or "(the base)",
            *(_measure(v.measures.get(key), key) for key in MEASURES),
            f"{v.dataset_s:,.0f} ({v.own_s:,.0f})",
            f"{v.planner_s:,.0f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Spearman's rank correlation of mean success (all tiers) with each measure:", ""]
    for c in table.correlations:
        rho = "–" if c.rho is None else f"{c.rho:+.2f}"
        lines.append(f"- {MEASURES[c.measure].label}: rho = {rho} over {c.variants} variants")
    return "\n".join(lines) + "\n"
