"""``worlds import-dynabarn``: DynaBARN's ``.world`` files and obstacle keyframes as one worlds file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from lfhcp_data.cli.options import command, console
from lfhcp_data.evaluate.import_dynabarn import DEFAULT_TIERS, summary_counts, write_worlds_file
from lfhcp_data.evaluate.import_dynabarn import import_dynabarn as convert


@command
def import_dynabarn(
    world_dir: Annotated[
        Path,
        typer.Argument(
            help="Folder of DynaBARN's world_N.world files (the-barn-challenge: jackal_helper/worlds/DynaBARN).",
            show_default=False,
        ),
    ],
    keyframes: Annotated[
        Path,
        typer.Argument(
            help="The obstacles' keyframes: a JSON or CSV file (docs/evaluation.md), or a folder of plugin "
            "sources (obs_N.cc) or compiled plugins (the-barn-challenge: jackal_helper/plugins).",
            show_default=False,
        ),
    ],
    *,
    out: Annotated[
        Path, typer.Option("--out", help="The worlds JSON file to write (replaced whole, or not at all).")
    ],
    tiers: Annotated[
        str,
        typer.Option(
            "--tiers", help="Tier of each world index, NAME=FIRST-LAST ranges (both ends included)."
        ),
    ] = DEFAULT_TIERS,
) -> None:
    """Write a worlds file from DynaBARN's .world files and their obstacles' keyframes.

    Walls are the worlds' boxes, obstacles their cylinders, each moving as Gazebo plays its plugin's
    looping PoseAnimation (interpolation gazebo); the robot starts at (11, 0) facing -x and drives to
    (-9, 0), as the BARN challenge's run.py does. What is skipped or repaired in the (not strictly
    XML) .world files is printed, one line per kind with its count. The file runs with
    lfhcp-data evaluate PLANNER --worlds OUT.
    """
    worlds = convert(world_dir, keyframes, tiers)
    write_worlds_file(worlds, out)
    counts = summary_counts(worlds)
    shown = ", ".join(f"{tier} {n} ({k} obstacles)" for tier, (n, k) in counts.items())
    console.print(
        f"[green]✓[/] worlds import-dynabarn: {len(worlds.worlds)} worlds: {shown} -> {out}", highlight=False
    )
