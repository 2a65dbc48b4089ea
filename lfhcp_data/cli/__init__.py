"""The ``lfhcp-data`` command line: a thin Typer layer over the stages, the store and the datasets.

One module per command group, each a ``typer.Typer()`` of its own; the options several commands
share are declared once in :mod:`.options`. The root lists every command from :data:`COMMANDS`
(name, module, help panel, one-line summary) and imports a command's module only to run it or to
show its own help, so ``lfhcp-data --help`` answers at once and loads neither torch nor the data
stack. A command's summary here is the first line of its own help (a test keeps them equal).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup

from lfhcp_data import version as _version_module

STAGES_PANEL = "Pipeline stages"
DATASETS_PANEL = "Datasets"
PLANNER_PANEL = "Planner and evaluation"
TOOLS_PANEL = "Tools"


@dataclass(frozen=True)
class CommandEntry:
    """Where a command lives (a module of this package, holding ``app``), its help panel and its one-line summary."""

    module: str
    panel: str
    summary: str


#: Every command, in the order the root's help lists them within each panel.
COMMANDS: dict[str, CommandEntry] = {
    "generate": CommandEntry(
        "run",
        STAGES_PANEL,
        "Run every stage in order, skipping those already complete for the current configuration.",
    ),
    "status": CommandEntry(
        "status",
        STAGES_PANEL,
        "Show each stage's state: complete, stale (and why: code, config or inputs), partial or missing.",
    ),
    "ingest": CommandEntry("run", STAGES_PANEL, "Read odometry recordings into the run's typed 50 Hz table."),
    "window": CommandEntry(
        "run",
        STAGES_PANEL,
        "Cut the odometry into windows: one 233-step plan each, with its encoder input and reference points.",
    ),
    "hallucinate": CommandEntry(
        "run",
        STAGES_PANEL,
        "Train the hallucination network h_psi (phase 1 where, phase 2 when) on the windows.",
    ),
    "filter": CommandEntry(
        "run",
        STAGES_PANEL,
        "Draw critical points from h_psi, keep the few that make each plan, and the windows they make.",
    ),
    "sample": CommandEntry(
        "run",
        STAGES_PANEL,
        "Draw obstacle trajectories through each accepted window's critical points, and the augmentations.",
    ),
    "render": CommandEntry(
        "run", STAGES_PANEL, "Render every sequence's LiDAR scans into dataset format v1."
    ),
    "coverage": CommandEntry(
        "coverage",
        STAGES_PANEL,
        "Dataset Coverage Score of all 15 component subsets (paper Table II), of DATASET or of the run.",
    ),
    "report": CommandEntry(
        "run", STAGES_PANEL, "Write the run's self-contained HTML report (figures embedded, no network)."
    ),
    "publish": CommandEntry(
        "dataset",
        DATASETS_PANEL,
        "Publish a run's render output as DEST/X.Y.Z/: data, manifest, card, report; dataset.json last.",
    ),
    "verify": CommandEntry(
        "dataset",
        DATASETS_PANEL,
        "Check every file of a published version, a run's render folder or a planner folder against its manifest.",
    ),
    "inspect": CommandEntry(
        "dataset",
        DATASETS_PANEL,
        "Summarise a published version: version, format, counts, shapes, bytes, DCS, lineage, command.",
    ),
    "export": CommandEntry(
        "export",
        DATASETS_PANEL,
        "Export DATASET to another ecosystem's format, streaming chunk by chunk; an interrupted export resumes.",
    ),
    "view": CommandEntry(
        "export",
        DATASETS_PANEL,
        "Serve a local page (127.0.0.1 only, works offline) to scrub through DATASET's sequences.",
    ),
    "train-planner": CommandEntry(
        "planner",
        PLANNER_PANEL,
        "Train the transformer planner on DATASET... (and/or --run) into a versioned planner folder.",
    ),
    "evaluate": CommandEntry(
        "evaluate", PLANNER_PANEL, "Run every planner over every world in closed loop and write the results."
    ),
    "experiment": CommandEntry(
        "experiment",
        PLANNER_PANEL,
        "Build each variant's dataset, train a planner per training seed, evaluate all on the same worlds, tabulate.",
    ),
    "worlds": CommandEntry(
        "worlds",
        PLANNER_PANEL,
        "Worlds files for evaluate: import DynaBARN's worlds, or print a worlds file's per-tier statistics.",
    ),
    "pipelines": CommandEntry(
        "pipelines",
        TOOLS_PANEL,
        "List the shipped pipelines, or print one to copy and edit: lfhcp-data pipelines paper > mine.toml.",
    ),
    "schemas": CommandEntry(
        "schemas",
        TOOLS_PANEL,
        "The JSON Schemas of manifests, configuration, tables and documents: list them, or write them to FOLDER.",
    ),
}


def load_command(name: str) -> TyperCommand | TyperGroup:
    """The command (or command group) ``name`` of :data:`COMMANDS`, importing its module."""
    entry = COMMANDS[name]
    module = importlib.import_module(f"{__name__}.{entry.module}")
    command = typer.main.get_group(module.app).commands.get(name)
    if not isinstance(command, TyperCommand | TyperGroup):
        raise TypeError(f"{entry.module}.app has no command {name!r}")
    return command


class LazyGroup(TyperGroup):
    """The root group: lists :data:`COMMANDS` from their summaries, loads a command when it is used."""

    _listing = False

    def list_commands(self, ctx: Any) -> list[str]:  # ctx: the click Context typer vendors
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> TyperCommand | TyperGroup | None:
        entry = COMMANDS.get(cmd_name)
        if entry is None:
            return None
        if self._listing:  # the root's help: a stand-in that carries the summary, nothing imported
            return TyperCommand(
                cmd_name, help=entry.summary, short_help=entry.summary, rich_help_panel=entry.panel
            )
        return load_command(cmd_name)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False


app = typer.Typer(
    name="lfhcp-data",
    cls=LazyGroup,
    help="Turn robot odometry into versioned LfH-CP training datasets for dynamic-obstacle planners.",
    no_args_is_help=True,
    rich_markup_mode="rich",
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"lfhcp-data {_version_module.__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """lfhcp-data: Learning from Hallucinating Critical Points, as a resumable, versioned pipeline."""


def main() -> None:
    """Console-script entry point."""
    app()
