"""``evaluate``: closed-loop navigation of planners among moving obstacles (DynaBARN's protocol), versioned
(:func:`lfhcp_data.evaluate.artefact.evaluate_folder`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from lfhcp_data.cli.options import Workers, command, console, key_values
from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.artefact import evaluate_folder
from lfhcp_data.evaluate.run import DYNABARN_LIKE, MAX_TRIALS
from lfhcp_data.evaluate.settings import settings_from
from lfhcp_data.evaluate.summary import EvaluationSummary

app = typer.Typer()

PlannersArg = Annotated[
    list[str],
    typer.Argument(
        help="Planners: straight, dwa, another registered name, an import path package.module:factory, or a folder train-planner wrote.",
        show_default=False,
    ),
]
PlannerOptionOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--planner-option",
        help="[PLANNER:]KEY=VALUE, a keyword option of a planner's factory (values read as JSON when they parse); "
        "PLANNER may be left out when one planner is not a folder (repeatable).",
    ),
]


@app.command(name="evaluate")
@command
def evaluate_command(
    planners: PlannersArg,
    *,
    out: Annotated[
        str,
        typer.Option(
            "--out", help="Folder of the results (episodes, trajectories, summary, worlds, page, manifest)."
        ),
    ],
    worlds: Annotated[
        str,
        typer.Option(
            "--worlds",
            help=f"{DYNABARN_LIKE} (the paper's 60 worlds, generated from --seed) or a worlds JSON file.",
        ),
    ] = DYNABARN_LIKE,
    trials: Annotated[
        int,
        typer.Option("--trials", help=f"Trials per world and planner, 1 to {MAX_TRIALS} (paper: 2)."),
    ] = 2,
    seed: Annotated[
        int,
        typer.Option(
            "--seed", min=0, help="Seed of the generated worlds and of each trial's obstacle start times."
        ),
    ] = 0,
    safety: Annotated[
        bool,
        typer.Option(
            "--safety/--no-safety",
            help="The deployment's safety check (stop, then back up) for learned planners.",
        ),
    ] = True,
    planner_option: PlannerOptionOpt = None,
    sim: Annotated[
        list[str] | None,
        typer.Option(
            "--sim",
            help="KEY=VALUE, a simulator or deployment setting (repeatable): substeps, contact_step_m, control_hz, "
            "scan_every, footprint_length, footprint_width, max_speed, max_accel, max_yaw_accel, latency_steps, trial_offset_max_s, ... "
            "(lfhcp_data/evaluate/settings.py); recorded in summary.json and part of the fingerprint.",
        ),
    ] = None,
    workers: Workers,
) -> None:
    """Run every planner over every world in closed loop and write the results.

    Prints success, collision and timeout rates with 95 % intervals per planner and tier; the same
    command twice is a no-op, any change (planner, worlds, settings) runs it again.
    """
    options = planner_options(planner_option or [], planners)
    settings = settings_from(key_values(sim, "--sim"))
    done = evaluate_folder(
        planners,
        out,
        worlds=worlds,
        trials=trials,
        seed=seed,
        safety=safety,
        workers=workers.n_workers,
        planner_options=options,
        settings=settings,
        console=console,
    )
    console.print(
        f"[green]✓[/] evaluate: {'done' if done.built else 'complete, skipped'} ({done.manifest.fingerprint[:12]}) -> {out}",
        highlight=False,
    )
    print_summary(Console(), done.summary)


def planner_options(items: list[str], planners: list[str]) -> dict[str, dict[str, Any]]:
    """``--planner-option [PLANNER:]KEY=VALUE`` items as planner -> options. PLANNER is everything
    before the last colon (an import path has one too); without it, the only planner given by name
    or import path."""
    found: dict[str, dict[str, Any]] = {}
    for item in items:
        head, sep, raw = item.rpartition("=")
        planner, _, key = head.rpartition(":")
        if not sep or not key.isidentifier():
            raise InputError(
                "--planner-option",
                item,
                "not [PLANNER:]KEY=VALUE",
                "write e.g. --planner-option dwa:max_vel_x=1.0",
            )
        if not planner:
            named = [p for p in planners if ":" in p or not _is_folder(p)]
            if len(named) != 1:
                raise InputError(
                    "--planner-option",
                    item,
                    f"{len(named)} planners could take it",
                    "prefix the planner: --planner-option PLANNER:KEY=VALUE",
                )
            planner = named[0]
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        found.setdefault(planner, {})[key] = value
    return found


def _is_folder(name: str) -> bool:
    return Path(name).is_dir()


def print_summary(out: Console, summary: EvaluationSummary) -> None:
    """One table: per planner and tier, success, collision and timeout rates (95 % intervals), time and score."""
    table = Table(
        title=f"closed loop: {summary.worlds} worlds x {summary.trials} trials ({summary.worlds_source})"
    )
    for col in ("planner", "tier", "episodes", "success %", "collision %", "timeout %", "time s", "score"):
        table.add_column(col, justify="left" if col in ("planner", "tier") else "right")
    for planner in summary.planners:
        for g in planner.groups:
            rate = lambda r: f"{100 * r.rate:.1f} [{100 * r.low:.0f}, {100 * r.high:.0f}]"  # noqa: E731
            table.add_row(
                planner.planner + (" (privileged)" if planner.privileged else ""),
                g.group,
                str(g.episodes),
                rate(g.success),
                rate(g.collision),
                rate(g.timeout),
                "" if g.time_s.mean is None else f"{g.time_s.mean:.1f}",
                "" if g.score.mean is None else f"{g.score.mean:.3f}",
            )
    out.print(table)
    print_failures(out, summary)
    if summary.seed_groups:
        print_seed_groups(out, summary)


def print_failures(out: Console, summary: EvaluationSummary) -> None:
    """Per planner and tier, what the collisions were (summary.json's failures; docs/evaluation.md):
    obstacle / wall hits, front / side / rear, robot stopped / reversing, the safety check had
    intervened, obstacles never in a scan, the mean time from first seen to contact."""
    columns = ("planner", "tier", "coll.", "obst/wall", "f/s/r", "stop/rev", "safety", "unseen")
    table = Table(
        title="collisions: hit obstacle/wall, front/side/rear, robot stopped/reversing, safety had "
        "intervened, obstacle never in a scan, mean s from first seen (episodes.parquet: each one)"
    )
    for col in (*columns, "seen s"):
        table.add_column(col, justify="left" if col in ("planner", "tier") else "right")
    for planner in summary.planners:
        for g in planner.groups:
            f = g.failures
            if f is None:
                continue
            table.add_row(
                planner.planner,
                g.group,
                str(f.collisions),
                f"{f.obstacle}/{f.wall}",
                f"{f.front}/{f.side}/{f.rear}",
                f"{f.stopped}/{f.reversing}",
                str(f.intervened),
                str(f.unseen),
                "" if f.warning_s.mean is None else f"{f.warning_s.mean:.1f}",
            )
    out.print(table)


def print_seed_groups(out: Console, summary: EvaluationSummary) -> None:
    """Per seed group and tier: success pooled over the seeds (95 % interval), their mean +- sd, each seed's."""
    table = Table(title="learned planners that differ only by training seed, as one row")
    for col in (
        "planners",
        "seeds",
        "tier",
        "episodes",
        "success % pooled",
        "mean +- sd",
        "per seed",
        "collision %",
    ):
        table.add_column(col, justify="left" if col in ("planners", "seeds", "tier", "per seed") else "right")
    for group in summary.seed_groups:
        for g in group.groups:
            spread = "" if g.sd is None else f" +- {100 * g.sd:.1f}"
            table.add_row(
                group.label,
                ", ".join(map(str, group.seeds)),
                g.group,
                str(g.episodes),
                f"{100 * g.success.rate:.1f} [{100 * g.success.low:.0f}, {100 * g.success.high:.0f}]",
                f"{100 * g.mean:.1f}{spread}",
                " / ".join(f"{100 * r:.1f}" for r in g.seed_success),
                f"{100 * g.collision.rate:.1f}",
            )
    out.print(table)
