"""``status``: every stage's state, fingerprint, rows and time, as a table or JSON."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from ..stages.runner import plan_stages
from ..store.run import StageState
from .common import DEFAULT_RUN, PipelineOpt, RunOpt, RunOptionOpt, SetOpt, options, reports_errors, resolve

STATE_STYLE = {StageState.COMPLETE: "green", StageState.STALE: "yellow", StageState.PARTIAL: "magenta", StageState.MISSING: "dim"}


def register(app: typer.Typer) -> None:
    """Add ``status`` to ``app``."""

    @app.command()
    @reports_errors
    def status(
        run: RunOpt = DEFAULT_RUN,
        run_option: RunOptionOpt = None,
        pipeline: PipelineOpt = "quick",
        set_: SetOpt = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print JSON for scripts.")] = False,
    ) -> None:
        """Show each stage's state for the current configuration: complete, stale, partial or missing."""
        store, config = resolve(run, run_option, pipeline, set_)
        plans = plan_stages(store, config, options())
        stages = []
        for p in plans:
            m = p.manifest
            stages.append({
                "name": p.stage.name,
                "state": p.state.value,
                "fingerprint": p.fingerprint,
                "built_fingerprint": m.fingerprint if m else None,
                "outputs": {o.path: {"bytes": o.bytes, "sha256": o.sha256} for o in m.outputs} if m else {},
                "rows": m.rows if m else {},
                "wall_time_s": m.wall_time_s if m else None,
            })
        if as_json:
            typer.echo(json.dumps({"run": str(store.root), "stages": stages}, indent=2))
            return
        table = Table(title=f"run {store.root}")
        for col in ("stage", "state", "fingerprint", "rows", "time"):
            table.add_column(col)
        for p, s in zip(plans, stages):
            rows = ", ".join(f"{k} {v:,}" for k, v in s["rows"].items())
            time_s = f"{s['wall_time_s']:.1f} s" if s["wall_time_s"] is not None else ""
            fp = (p.fingerprint or "?")[:12]
            table.add_row(s["name"], f"[{STATE_STYLE[p.state]}]{s['state']}[/]", fp, rows, time_s)
        Console().print(table)
