"""``worlds``: worlds files for ``evaluate``, brought in from DynaBARN's release and compared.

A group of its own commands, each in its module: ``import-dynabarn``
(:mod:`lfhcp_data.cli.worlds_import`) and ``stats`` (:mod:`lfhcp_data.cli.worlds_stats`).
"""

from __future__ import annotations

import typer

from lfhcp_data.cli.worlds_import import import_dynabarn
from lfhcp_data.cli.worlds_stats import stats

app = typer.Typer()
group = typer.Typer(
    help="Worlds files for evaluate: import DynaBARN's worlds, or print a worlds file's per-tier statistics.",
    no_args_is_help=True,
)
group.command("import-dynabarn")(import_dynabarn)
group.command("stats")(stats)
app.add_typer(group, name="worlds")
