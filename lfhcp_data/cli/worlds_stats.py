"""``worlds stats``: a worlds file's per-tier statistics, to compare two worlds files side by side."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from lfhcp_data.cli.options import JsonOpt, command
from lfhcp_data.evaluate.dynabarn import DynabarnConfig, generate_worlds
from lfhcp_data.evaluate.run import DYNABARN_LIKE
from lfhcp_data.evaluate.world_stats import StatsSettings, TierRow, tier_table, world_arrays
from lfhcp_data.evaluate.worlds import WorldsFile, read_worlds


@command
def stats(
    files: Annotated[
        list[str],
        typer.Argument(
            help=f"Worlds JSON files, or {DYNABARN_LIKE} (the generated worlds of --seed).",
            show_default=False,
        ),
    ],
    *,
    seed: Annotated[int, typer.Option("--seed", min=0, help=f"Seed of {DYNABARN_LIKE}.")] = 0,
    corridor: Annotated[
        float,
        typer.Option(
            "--corridor",
            min=0.0,
            max=100.0,
            help="Half-width of the robot's corridor from start to goal (m; default half the Jackal's width).",
        ),
    ] = StatsSettings().corridor_half_width_m,
    as_json: JsonOpt = False,
) -> None:
    """Print a worlds file's per-tier statistics: obstacles per world, segment speed, speed as played
    (p50/p95/max), path order (lowest polynomial degree through the keyframes within 5 cm) and the
    obstacles entering (and, over time, in) the robot's corridor; several files give one row each
    per tier, side by side. docs/evaluation.md says how each number is measured."""
    settings = StatsSettings(corridor_half_width_m=corridor)
    tables = {
        name: tier_table([world_arrays(w) for w in load(name, seed).worlds], settings) for name in files
    }
    if as_json:
        typer.echo(
            json.dumps({name: [r.model_dump() for r in rows] for name, rows in tables.items()}, indent=1)
        )
        return
    print_tables(Console(width=max(Console().width, 150)), tables)


def load(name: str, seed: int) -> WorldsFile:
    """``dynabarn-like`` generated from ``seed``, or the worlds file ``name``."""
    return generate_worlds(DynabarnConfig(seed=seed)) if name == DYNABARN_LIKE else read_worlds(Path(name))


def print_tables(console: Console, tables: dict[str, list[TierRow]]) -> None:
    """One table: a row per tier and file, the files of a tier together, tiers in the order they
    first appear, ``all`` last."""
    table = Table(title="worlds per tier")
    for header in (
        "tier",
        "file",
        "worlds",
        "obstacles\nmin-max (mean)",
        "segment m/s\np50 / p95",
        "played m/s\np50 / p95 / max",
        "order\nmean / p50 / >=3",
        "corridor\nentering / at once",
        "interp.",
    ):
        table.add_column(header, justify="left" if header in ("tier", "file", "interp.") else "right")
    tiers = [t for t in dict.fromkeys(r.tier for rows in tables.values() for r in rows) if t != "all"]
    for tier in [*tiers, "all"]:
        for name, rows in tables.items():
            for r in (r for r in rows if r.tier == tier):
                table.add_row(
                    tier,
                    name,
                    str(r.worlds),
                    f"{r.obstacles_min}-{r.obstacles_max} ({r.obstacles_mean:.2f})",
                    f"{r.segment_speed_p50:.2f} / {r.segment_speed_p95:.2f}",
                    f"{r.spline_speed_p50:.2f} / {r.spline_speed_p95:.2f} / {r.spline_speed_max:.1f}",
                    f"{r.order_mean:.2f} / {r.order_p50:.0f} / {100 * r.order_3_plus:.0f} %",
                    f"{r.corridor_entering:.2f} / {r.corridor_occupancy:.2f}",
                    r.interpolation,
                )
    console.print(table)
