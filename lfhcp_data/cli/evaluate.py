"""``evaluate``: closed-loop navigation of planners among moving obstacles (DynaBARN's protocol), versioned.

The output folder is an artefact folder (:mod:`lfhcp_data.store.artefact`): keyed by a fingerprint of
the evaluation's code, its settings, the worlds' content and each learned planner's fingerprint, so
the same command twice is a no-op and any change runs it again.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from ..errors import InputError
from ..evaluate.planners import BUILTIN
from ..evaluate.run import DYNABARN_LIKE, evaluate, load_worlds
from ..evaluate.settings import EvaluationSettings
from ..evaluate.summary import EvaluationSummary
from ..layout import EVALUATION_SUMMARY
from ..store.artefact import ArtefactFolder, Built, build_artefact
from ..store.location import StorePath
from .options import Execution, command, console

app = typer.Typer()

PlannersArg = Annotated[list[str], typer.Argument(help="Planners: straight, dwa, or a folder train-planner wrote (repeatable).", show_default=False)]


@app.command(name="evaluate")
@command
def evaluate_command(
    planners: PlannersArg,
    *,
    out: Annotated[str, typer.Option("--out", help="Folder of the results (episodes, trajectories, summary, worlds, page, manifest).")],
    worlds: Annotated[str, typer.Option("--worlds", help=f"{DYNABARN_LIKE} (the paper's 60 worlds, generated from --seed) or a worlds JSON file.")] = DYNABARN_LIKE,
    trials: Annotated[int, typer.Option("--trials", min=1, help="Trials per world and planner (paper: 2).")] = 2,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the generated worlds and of each trial's obstacle start times.")] = 0,
    safety: Annotated[bool, typer.Option("--safety/--no-safety", help="The deployment's safety check (stop, then back up) for learned planners.")] = True,
    execution: Execution,
) -> None:
    """Run every planner over every world in closed loop and write the results; print success, collision and timeout rates."""
    settings = EvaluationSettings()
    resolved = load_worlds(worlds, seed)  # a bad worlds file fails here, before any folder is touched
    inputs = {"worlds": hashlib.sha256(resolved.model_dump_json().encode()).hexdigest(), **{f"planner{i}": _planner_fingerprint(p) for i, p in enumerate(planners)}}
    config = {"planners": planners, "worlds": worlds, "trials": trials, "seed": seed, "safety": safety, "settings": settings.model_dump(mode="json")}
    options = execution.options()

    def build(folder: StorePath) -> Built:
        with options.pool, options.open_executor() as pool:
            summary = evaluate(planners, worlds, folder, trials=trials, seed=seed, safety=safety, executor=pool, console=console, settings=settings)
        every = {p.planner: next(g for g in p.groups if g.group == "all") for p in summary.planners}
        return Built(rows={"episodes": sum(g.episodes for g in every.values())},
                     counts={f"success.{name}": g.success.rate for name, g in every.items()})

    manifest, built = build_artefact(out, "evaluate", "lfhcp_data.evaluate.run", config, inputs, build)
    console.print(f"[green]✓[/] evaluate: {'done' if built else 'complete, skipped'} ({manifest.fingerprint[:12]}) -> {out}", highlight=False)
    print_summary(Console(), EvaluationSummary.model_validate_json((Path(out) / EVALUATION_SUMMARY).read_text()))


def _planner_fingerprint(name: str) -> str:
    """A built-in planner by name (its code is the evaluation's), a planner folder by its build's fingerprint."""
    if name in BUILTIN:
        return name
    manifest = ArtefactFolder(name).manifest()
    if manifest is None:
        raise InputError(name, "planner", "not a complete planner folder (no _COMPLETE manifest)", "give a folder lfhcp-data train-planner finished, or straight, dwa")
    return manifest.fingerprint


def print_summary(out: Console, summary: EvaluationSummary) -> None:
    """One table: per planner and tier, success, collision and timeout rates (95 % intervals), time and score."""
    table = Table(title=f"closed loop: {summary.worlds} worlds x {summary.trials} trials ({summary.worlds_source})")
    for col in ("planner", "tier", "episodes", "success %", "collision %", "timeout %", "time s", "score"):
        table.add_column(col, justify="left" if col in ("planner", "tier") else "right")
    for planner in summary.planners:
        for g in planner.groups:
            rate = lambda r: f"{100 * r.rate:.1f} [{100 * r.low:.0f}, {100 * r.high:.0f}]"  # noqa: E731
            table.add_row(planner.planner, g.group, str(g.episodes), rate(g.success), rate(g.collision), rate(g.timeout),
                          "" if g.time_s.mean is None else f"{g.time_s.mean:.1f}", "" if g.score.mean is None else f"{g.score.mean:.3f}")
    out.print(table)
