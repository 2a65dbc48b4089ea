"""``status``: every stage's state, fingerprint, rows and time, and why a stale stage is stale."""

from __future__ import annotations

import json

import typer
from rich.console import Console
from rich.table import Table

from lfhcp_data.cli.options import JsonOpt, PipelineChoice, RunStore, command, console
from lfhcp_data.errors import InputError
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import plan_stages
from lfhcp_data.stages.staleness import config_changes
from lfhcp_data.store.artefact import StageState

app = typer.Typer()

STATE_STYLE = {
    StageState.COMPLETE: "green",
    StageState.STALE: "yellow",
    StageState.PARTIAL: "magenta",
    StageState.MISSING: "dim",
}


@app.command()
@command
def status(*, store: RunStore, choice: PipelineChoice, as_json: JsonOpt = False) -> None:
    """Show each stage's state: complete, stale (and why: code, config or inputs), partial or missing.

    The states are those of the pipeline asked for; by default, the one the run was made with.
    """
    run = store.run_dir()
    chosen = choice.resolve(run, announce=not as_json)  # a bad pipeline or --set is reported first
    if not run.exists():
        raise InputError(
            store.run,
            "--run",
            "no run here (no pipeline.json and no stage folder)",
            f"give the --run of an existing run, or make one with lfhcp-data generate --run {store.run}",
        )
    plans = plan_stages(run, chosen.pipeline.config, RunOptions(console=console))
    stages = []
    for p in plans:
        m = p.manifest
        stages.append(
            {
                "name": p.stage.name,
                "state": p.state.value,
                "fingerprint": p.fingerprint,
                "built_fingerprint": m.fingerprint if m else None,
                "code": p.code.sha256,
                "reasons": p.reasons.as_json() if p.reasons else None,
                "outputs": {o.path: {"bytes": o.bytes, "sha256": o.sha256} for o in m.outputs} if m else {},
                "rows": m.rows if m else {},
                "wall_time_s": m.wall_time_s if m else None,
            }
        )
    if as_json:
        recorded = chosen.recorded
        pipeline = {
            "source": chosen.pipeline.source,
            "overrides": list(chosen.pipeline.overrides),
            "recorded": None
            if recorded is None
            else {"source": recorded.pipeline, "overrides": recorded.overrides},
            "differs": []
            if recorded is None
            else [
                {"key": c.key, "old": c.old, "new": c.new}
                for c in config_changes(recorded.config, chosen.pipeline.config.model_dump(mode="json"))
            ],
        }
        typer.echo(json.dumps({"run": str(run.root), "pipeline": pipeline, "stages": stages}, indent=2))
        return
    table = Table(
        title=f"run {run.root} (pipeline {chosen.pipeline.source}{''.join(' --set ' + o for o in chosen.pipeline.overrides)})"
    )
    for col in ("stage", "state", "fingerprint", "rows", "time", "why"):
        table.add_column(col)
    for p in plans:
        m = p.manifest
        rows = ", ".join(f"{k} {v:,}" for k, v in m.rows.items()) if m else ""
        time_s = f"{m.wall_time_s:.1f} s" if m else ""
        lines = p.reasons.lines() if p.reasons else []
        why = "\n".join(lines[:6] + ([f"... {len(lines) - 6} more"] if len(lines) > 6 else []))
        table.add_row(
            p.stage.name,
            f"[{STATE_STYLE[p.state]}]{p.state.value}[/]",
            (p.fingerprint or "?")[:12],
            rows,
            time_s,
            why,
        )
    Console().print(table)
