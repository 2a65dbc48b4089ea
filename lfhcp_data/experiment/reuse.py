"""Variants share the stages they do not change: a stage complete in one run for the fingerprint
another run expects is put into that run as it is (hard links; a copy across file systems).

A fingerprint covers the stage's code, its resolved configuration and its upstream fingerprints
(:func:`lfhcp_data.stages.runner.plan_stages`), so a stage folder with the same fingerprint is the
same bytes the run would have built: taking it is a no-op the run could not tell from building it.
Hard links are safe because nothing in a run is rewritten in place: every output is written under a
temporary name and renamed, and a stage that re-runs removes its folder first.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from lfhcp_data.config.pipeline import PipelineConfig
from lfhcp_data.errors import InputError
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.runner import plan_stages
from lfhcp_data.store import atomic
from lfhcp_data.store.artefact import StageState
from lfhcp_data.store.location import is_remote, list_files
from lfhcp_data.store.lock import RunLock
from lfhcp_data.store.run import RunDir


def share_stages(
    run: RunDir, pipeline: PipelineConfig, options: RunOptions, donors: Sequence[RunDir]
) -> list[str]:
    """Give ``run`` each stage that is not complete in it but is complete, for the fingerprint it
    expects, in one of ``donors`` (local runs, the first that has it); returns the stages taken.
    Runs under ``run``'s lock; a donor's stage folder holding a link or a special file is refused."""
    if is_remote(run.root) or any(is_remote(d.root) for d in donors):
        raise InputError(str(run.root), "run", "shares stages only between local runs", "give a local --out")
    taken = []
    with RunLock(run.root, wait_s=options.wait_s):
        for plan in plan_stages(run, pipeline, options):
            name = plan.stage.name
            if plan.state is StageState.COMPLETE or plan.fingerprint is None:
                continue
            donor = next((d for d in donors if d.state(name, plan.fingerprint) is StageState.COMPLETE), None)
            if donor is not None:
                place_copy(Path(str(donor.stage_dir(name))), Path(str(run.stage_dir(name))))
                taken.append(name)
    return taken


def place_copy(source: Path, target: Path) -> None:
    """Make ``target`` a copy of the folder ``source`` (hard links where the file system allows),
    built under a temporary name and renamed into place, so ``target`` is whole or absent."""
    files = list_files(source)  # refuses links and special files
    staging = atomic.tmp_sibling(target)
    atomic.remove(staging)
    for rel in files:
        dest = staging / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(source / rel, dest)
        except OSError:  # another file system, or one without hard links
            shutil.copy2(source / rel, dest)
    staging.mkdir(parents=True, exist_ok=True)  # a stage folder with no files is still a folder
    atomic.remove(target)
    os.replace(staging, target)
    atomic.fsync_dir(target.parent)
