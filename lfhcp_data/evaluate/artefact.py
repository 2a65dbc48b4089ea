"""An evaluation as a versioned artefact folder (:mod:`lfhcp_data.store.artefact`).

The folder is keyed by a fingerprint of the evaluation's code, its settings, the worlds' content
and each planner's fingerprint (a learned planner's folder, a factory's code and options): the same
call twice is a no-op and any change runs it again. The CLI's ``evaluate`` is this function.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rich.console import Console

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.planners import planner_fingerprint
from lfhcp_data.evaluate.run import DYNABARN_LIKE, check_trials, load_worlds, planner_specs, run_evaluation
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.layout import EVALUATION_SUMMARY
from lfhcp_data.store.artefact import ArtefactFolder, Built, build_artefact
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
    resolved = load_worlds(worlds, seed)
    specs = planner_specs(planners, safety, planner_options)
    inputs = {
        "worlds": hashlib.sha256(resolved.model_dump_json().encode()).hexdigest(),
        **{f"planner{i}": planner_fingerprint(spec, _folder_fingerprint) for i, spec in enumerate(specs)},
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


def _folder_fingerprint(folder: str) -> str:
    manifest = ArtefactFolder(folder).manifest()
    if manifest is None:
        raise InputError(
            folder,
            "planner",
            "not a complete planner folder (no _COMPLETE manifest)",
            "give a folder lfhcp-data train-planner finished",
        )
    return manifest.fingerprint
