"""An evaluation as a versioned artefact folder (:mod:`lfhcp_data.store.artefact`).

The folder is keyed by a fingerprint of the evaluation's code, its settings, the worlds' content
and each planner's fingerprint (a learned planner's folder fingerprint and the sha256 of its
weights and configuration, a factory's code and options): the same call twice is a no-op and any
change, down to weights swapped under an unchanged folder fingerprint, runs it again. The CLI's
``evaluate`` is this function.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners import PlannerSpec
from lfhcp_data.evaluate.run import DYNABARN_LIKE, check_trials, load_worlds, planner_specs, run_evaluation
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.layout import EVALUATION_SUMMARY
from lfhcp_data.store.artefact import ArtefactFolder, Built, build_artefact
from lfhcp_data.store.code_identity import code_identity
from lfhcp_data.store.hashing import fingerprint, sha256_file
from lfhcp_data.store.location import StorePath, store_path
from lfhcp_data.store.manifest import StageManifest

#: The module whose import graph is the evaluation's code identity.
EVALUATION_CODE = "lfhcp_data.evaluate.run"
ARTEFACT = "evaluate"


@dataclass(frozen=True)
class EvaluationFolder:
    """A complete evaluation folder: its manifest, whether this call ran it, and its summary."""

    manifest: StageManifest
    built: bool
    summary: EvaluationSummary


def evaluate_folder(
    planners: Sequence[str],
    out: str,
    *,
    worlds: str = DYNABARN_LIKE,
    trials: int = 2,
    seed: int = 0,
    safety: bool = True,
    workers: int = 1,
    planner_options: Mapping[str, Mapping[str, Any]] | None = None,
    settings: EvaluationSettings | None = None,
    console: Console | None = None,
) -> EvaluationFolder:
    """Evaluate ``planners`` into the folder ``out`` unless it is complete for this fingerprint (see
    :func:`lfhcp_data.evaluate.run.evaluate` for the arguments). Bad planners and worlds are refused
    before any folder is touched."""
    settings = settings or EvaluationSettings()
    check_trials(trials)
    resolved = load_worlds(worlds, seed, settings)
    specs = planner_specs(planners, safety, planner_options)
    inputs = {
        "worlds": hashlib.sha256(resolved.model_dump_json().encode()).hexdigest(),
        **{f"planner{i}": planner_fingerprint(spec) for i, spec in enumerate(specs)},
    }
    config = {
        "planners": list(planners),
        "worlds": worlds,
        "trials": trials,
        "seed": seed,
        "safety": safety,
        "planner_options": {name: dict(values) for name, values in (planner_options or {}).items()},
        "settings": settings.model_dump(mode="json"),
    }

    def build(folder: StorePath) -> Built:
        summary = run_evaluation(
            specs,
            resolved,
            folder,
            trials=trials,
            seed=seed,
            workers=workers,
            console=console,
            settings=settings,
        )
        every = {p.planner: next(g for g in p.groups if g.group == "all") for p in summary.planners}
        return Built(
            rows={"episodes": sum(g.episodes for g in every.values())},
            counts={f"success.{name}": g.success.rate for name, g in every.items()},
        )

    manifest, built = build_artefact(out, ARTEFACT, EVALUATION_CODE, config, inputs, build)
    summary = EvaluationSummary.model_validate_json((store_path(out) / EVALUATION_SUMMARY).read_text())
    return EvaluationFolder(manifest, built, summary)


def planner_fingerprint(spec: PlannerSpec) -> str:
    """What an evaluation's results depend on of a planner: a learned one's folder
    (:func:`folder_fingerprint`), else its factory's code (the factory module and every module of
    this package it reaches) and options."""
    if spec.factory is None:
        return folder_fingerprint(spec.label)
    module = spec.factory.partition(":")[0]
    return fingerprint(
        "planner", code_identity(module).sha256, {"factory": spec.factory, "options": dict(spec.options)}, {}
    )


def folder_fingerprint(folder: str) -> str:
    """A planner folder's fingerprint with the sha256 of its weights and configuration as its
    manifest records them, each checked against the file on disk (a plain file of that size and
    sha256), so weights swapped after training are refused, and weights swapped with their
    manifest rows change the fingerprint."""
    from lfhcp_data.planner.folder import CONFIG_FILE, WEIGHTS_FILE  # torch: learned planners only

    manifest = ArtefactFolder(folder).manifest()
    if manifest is None:
        raise InputError(
            folder,
            "planner",
            "not a complete planner folder (no _COMPLETE manifest)",
            "give a folder lfhcp-data train-planner finished",
        )
    recorded = {output.path: output for output in manifest.outputs}
    digests = {}
    for name in (WEIGHTS_FILE, CONFIG_FILE):
        path, row = Path(folder) / name, recorded.get(name)
        if row is None:
            raise InputError(
                str(path), "manifest", "not listed in the planner's manifest.json", "train the planner again"
            )
        try:
            info = os.lstat(path)
        except OSError as exc:
            raise InputError(
                str(path), "file", f"cannot be read ({exc.strerror})", "train the planner again"
            ) from None
        if not stat.S_ISREG(info.st_mode) or info.st_size != row.bytes or sha256_file(path) != row.sha256:
            problem = (
                "is not a plain file"
                if not stat.S_ISREG(info.st_mode)
                else "differs from what the planner's manifest.json records (replaced after training)"
            )
            raise InputError(str(path), "sha256", problem, "restore the file, or train the planner again")
        digests[name] = row.sha256
    return fingerprint("planner-folder", manifest.fingerprint, {}, digests)
