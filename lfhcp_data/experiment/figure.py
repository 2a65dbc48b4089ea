"""The experiment's figure: each variant's closed-loop success against each coverage measure, one
panel per measure, with the seeds' mean, the pooled 95 % interval and Spearman's rho in the title."""

from __future__ import annotations

from lfhcp_data.experiment.table import MEASURES, ExperimentTable, overall
from lfhcp_data.report.png import new_figure, png_bytes

DPI = 110


def success_against_measures(table: ExperimentTable) -> bytes:
    """PNG of success (all tiers, %) against every measure of ``MEASURES``; the baselines as
    horizontal lines (they have no dataset)."""
    fig = new_figure(4.0 * len(MEASURES), 3.6)
    axes = fig.subplots(1, len(MEASURES), squeeze=False)[0]
    rhos = {c.measure: c.rho for c in table.correlations}
    for ax, (key, measure) in zip(axes, MEASURES.items()):
        for row in table.variants:
            value = row.measures.get(key)
            if value is None:
                continue
            o = overall(row)
            ax.errorbar(
                [value],
                [100 * o.mean],
                yerr=[[100 * (o.mean - o.success.low)], [100 * (o.success.high - o.mean)]],
                fmt="o",
                capsize=3,
            )
            ax.annotate(
                row.name, (value, 100 * o.mean), textcoords="offset points", xytext=(4, 4), fontsize=7
            )
        for base in table.baselines:
            rate = 100 * overall(base).success.rate
            ax.axhline(rate, color="0.6", linestyle="--", linewidth=0.8)
            ax.annotate(
                base.planner, (0.01, rate), xycoords=("axes fraction", "data"), fontsize=7, color="0.4"
            )
        rho = rhos.get(key)
        ax.set_title(f"{measure.label}: rho = {'–' if rho is None else f'{rho:+.2f}'}", fontsize=9)
        ax.set_xlabel(measure.label)
        ax.set_ylabel("success % (all tiers)")
        ax.set_ylim(0, 100)
    return png_bytes(fig, DPI)
