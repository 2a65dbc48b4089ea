"""``experiment``: dataset variants trained and measured in closed loop, one table
(:func:`lfhcp_data.experiment.run.run_experiment`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from lfhcp_data.cli.options import Workers, command, console
from lfhcp_data.experiment.run import run_experiment
from lfhcp_data.experiment.spec import load_spec, recording_path, select_variants

app = typer.Typer()


@app.command(name="experiment")
@command
def experiment_command(
    spec: Annotated[
        str,
        typer.Argument(help="The experiment spec (TOML): base pipeline, variants, planner schedule, worlds."),
    ],
    *,
    out: Annotated[
        str,
        typer.Option(
            "--out", help="Folder of the experiment: runs, planners, evaluations and results (local)."
        ),
    ],
    recording: Annotated[
        str | None,
        typer.Option(
            "--recording",
            help="Odometry every dataset is built from ('synthetic' or a file); default: the spec's recording.",
            show_default=False,
        ),
    ] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="stage.key=value for every variant's dataset, after the spec's shared overrides (repeatable).",
        ),
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option(
            "--variant",
            help="Run and tabulate only this variant of the spec (repeatable); the others are left for a later run.",
        ),
    ] = None,
    workers: Workers,
) -> None:
    """Build each variant's dataset, train a planner per training seed, evaluate all on the same worlds, tabulate.

    Variants share every stage they do not change (by fingerprint); the same command twice is a
    no-op, a changed variant re-runs only what depends on it, a killed one resumes. Writes
    OUT/results/table.md, table.json and success_vs_coverage.png.
    """
    loaded = select_variants(load_spec(spec), only or [], spec)
    done = run_experiment(
        loaded,
        spec,
        Path(out),
        recording_path(loaded, spec, recording),
        extra=tuple(overrides or ()),
        workers=workers.n_workers,
        console=console,
    )
    console.print(
        f"[green]✓[/] experiment: {'done' if done.built else 'complete, skipped'} -> {done.results}",
        highlight=False,
    )
    typer.echo((done.results / "table.md").read_text(), nl=False)
