"""Run an experiment: datasets (stages shared by fingerprint), planners, evaluations, then the table.

Layout of ``OUT``::

    OUT/runs/<variant>/            the variant's run store (every stage, as `generate` makes it)
    OUT/planners/<variant>-t<seed> a planner folder per (variant, training seed)
    OUT/evaluations/<variant>/     the variant's planners in closed loop
    OUT/evaluations/baselines/     the spec's baselines on the same worlds, trials and settings
    OUT/results/                   table.md, table.json, success_vs_coverage.png (an artefact)

Every step is a fingerprinted artefact, so running the same spec again is a no-op, a changed
variant re-runs exactly what depends on it (its own stages from the first it changes, its planners,
its evaluation, the results) and a killed run resumes where it stopped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console

from lfhcp_data.config.pipeline import load_pipeline
from lfhcp_data.config.run_pipeline import RunPipeline
from lfhcp_data.dataset.publish import run_dataset
from lfhcp_data.errors import StageError
from lfhcp_data.evaluate.artefact import evaluate_folder
from lfhcp_data.evaluate.planners.learned import one_torch_thread
from lfhcp_data.evaluate.run import DYNABARN_LIKE
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.executors import LocalExecutor
from lfhcp_data.experiment.figure import success_against_measures
from lfhcp_data.experiment.reuse import share_stages
from lfhcp_data.experiment.spec import BASELINES, ExperimentSpec, ResolvedVariant, resolve_variants
from lfhcp_data.experiment.table import ExperimentTable, VariantResult, experiment_table, markdown
from lfhcp_data.layout import COVERAGE, COVERAGE_DOCUMENT
from lfhcp_data.planner.artefact import planner_folder
from lfhcp_data.progress import progress_bar
from lfhcp_data.stages.coverage.document import load_coverage
from lfhcp_data.stages.options import RunOptions
from lfhcp_data.stages.registry import stages_for
from lfhcp_data.stages.runner import run_stages
from lfhcp_data.store import atomic
from lfhcp_data.store.artefact import Built, build_artefact
from lfhcp_data.store.manifest import StageManifest
from lfhcp_data.store.run import RunDir

#: The module whose import graph (the figure, the table) is the results' code identity.
RESULTS_CODE = "lfhcp_data.experiment.figure"
RESULTS_ARTEFACT = "experiment"
TABLE_MD, TABLE_JSON, FIGURE = "table.md", "table.json", "success_vs_coverage.png"


@dataclass(frozen=True)
class PlannerTask:
    """One planner to train: the variant's run, the folder, the planner pipeline and its overrides."""

    variant: str
    seed: int
    run: str
    out: str
    pipeline: str
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class TrainedPlanner:
    """What a finished training reports back: its fingerprint, whether it trained now, its wall time."""

    fingerprint: str
    built: bool
    wall_time_s: float


def train_one(task: PlannerTask) -> TrainedPlanner:
    """Train (or find complete) one planner folder on one torch thread, so a planner is the same bytes
    alone or beside others in the pool. Runs in a worker process: it reads its configuration itself
    and prints nothing."""
    config = load_pipeline(task.pipeline, task.overrides).config.planner
    with one_torch_thread():
        manifest, built = planner_folder(
            [run_dataset(RunDir(task.run))], task.out, config, console=Console(quiet=True)
        )
    return TrainedPlanner(manifest.fingerprint, built, manifest.wall_time_s)


@dataclass(frozen=True)
class ExperimentResult:
    """The experiment's table and where its results lie."""

    table: ExperimentTable
    results: Path
    built: bool


def run_experiment(
    spec: ExperimentSpec,
    label: str,
    out: Path,
    recording: str,
    *,
    extra: Sequence[str] = (),
    workers: int = 1,
    console: Console | None = None,
) -> ExperimentResult:
    """Build, train, evaluate and tabulate ``spec`` into ``out`` (see the module notes).

    ``label`` names the spec in errors; ``recording`` is the odometry every dataset starts from;
    ``extra`` are overrides every variant takes after the spec's shared ones (the command line's
    ``--set``). Every override and the worlds are checked before anything runs.
    """
    console = console or Console(stderr=True)
    variants = resolve_variants(spec, label, tuple(extra))
    worlds = spec.evaluation.worlds
    if worlds != DYNABARN_LIKE:
        worlds = str((Path(label).parent / worlds).resolve())
    for seed in spec.planner.seeds:  # a bad planner override fails here, not in a worker
        load_pipeline(spec.planner.pipeline, planner_overrides(spec, seed))

    runs = {v.spec.name: RunDir(out / "runs" / v.spec.name) for v in variants}
    for v in variants:
        build_dataset(v, runs, recording, workers, console)
    trained = train_planners(spec, variants, runs, out, workers, console)

    evaluations = {}
    for v in variants:
        folders = [str(planner_dir(out, v.spec.name, seed)) for seed in spec.planner.seeds]
        evaluations[v.spec.name] = evaluate(
            spec, worlds, folders, out / "evaluations" / v.spec.name, workers, console
        )
    baselines = (
        evaluate(
            spec, worlds, list(spec.evaluation.baselines), out / "evaluations" / BASELINES, workers, console
        )
        if spec.evaluation.baselines
        else None
    )

    manifests = {v.spec.name: stage_manifests(runs[v.spec.name], v) for v in variants}
    # A stage folder belongs to the first variant (in the spec's order) holding its fingerprint; the
    # others share it. Read from the records, so the table says the same however often it is rebuilt.
    owner: dict[tuple[str, str], str] = {}
    for name, held in manifests.items():
        for stage, m in held.items():
            owner.setdefault((stage, m.fingerprint), name)
    results = []
    inputs: dict[str, str] = {}
    for v in variants:
        name, run = v.spec.name, runs[v.spec.name]
        held = manifests[name]
        shared = [stage for stage, m in held.items() if owner[(stage, m.fingerprint)] != name]
        inputs[f"{name}.coverage"] = held[COVERAGE].fingerprint
        inputs[f"{name}.evaluation"] = evaluations[name][1]
        results.append(
            VariantResult(
                name=name,
                description=v.spec.description,
                overrides=v.spec.set,
                coverage=load_coverage(run.stage_dir(COVERAGE) / COVERAGE_DOCUMENT),
                evaluation=evaluations[name][0],
                dataset_s=sum(m.wall_time_s for m in held.values()),
                own_s=sum(m.wall_time_s for stage, m in held.items() if stage not in shared),
                shared_stages=tuple(shared),
                planner_s=sum(trained[(name, seed)].wall_time_s for seed in spec.planner.seeds),
            )
        )
    if baselines is not None:
        inputs["baselines"] = baselines[1]
    table = experiment_table(
        spec.description,
        worlds if worlds == DYNABARN_LIKE else Path(worlds).name,
        spec.evaluation.trials,
        results,
        [] if baselines is None else baselines[0].planners,
    )

    def write(folder: Any) -> Built:
        atomic.write_text(folder / TABLE_MD, markdown(table))
        atomic.write_text(folder / TABLE_JSON, table.model_dump_json(indent=2) + "\n")
        atomic.write_bytes(folder / FIGURE, success_against_measures(table))
        return Built(rows={"variants": len(results)})

    config = {"spec": spec.model_dump(mode="json"), "extra": list(extra)}
    _, built = build_artefact(out / "results", RESULTS_ARTEFACT, RESULTS_CODE, config, inputs, write)
    return ExperimentResult(table, out / "results", built)


def stage_manifests(run: RunDir, variant: ResolvedVariant) -> dict[str, StageManifest]:
    """Every stage's manifest of the variant's complete run, in pipeline order."""
    held = {}
    for stage in stages_for(variant.pipeline.config):
        manifest = run.manifest(stage.name)
        if manifest is None:
            raise StageError(f"{run.root}: stage {stage.name}: not complete. Fix: run the experiment again")
        held[stage.name] = manifest
    return held


def planner_overrides(spec: ExperimentSpec, seed: int) -> tuple[str, ...]:
    """The planner pipeline's overrides for one training seed (the seed last, so it wins)."""
    return (*spec.planner.set, f"planner.seed={seed}")


def planner_dir(out: Path, variant: str, seed: int) -> Path:
    return out / "planners" / f"{variant}-t{seed}"


def build_dataset(
    variant: ResolvedVariant, runs: dict[str, RunDir], recording: str, workers: int, console: Console
) -> None:
    """Make the variant's run complete: first take every stage another run of the experiment (any
    variant's, of this spec or an earlier one) holds for the same fingerprint, then run the rest."""
    name = variant.spec.name
    run = runs[name]
    options = RunOptions(sources=(recording,), workers=workers, console=console)
    folder = Path(str(run.root))
    folder.parent.mkdir(parents=True, exist_ok=True)
    donors = [RunDir(d) for d in sorted(folder.parent.iterdir()) if d.is_dir() and d.name != name]
    taken = share_stages(run, variant.pipeline.config, options, donors)
    console.print(
        f"[bold]dataset {name}[/]: "
        + (f"{', '.join(taken)} shared with another variant" if taken else "no stage shared"),
        highlight=False,
    )
    run_stages(run, variant.pipeline.config, options, record=RunPipeline.of(variant.pipeline))


def train_planners(
    spec: ExperimentSpec,
    variants: Sequence[ResolvedVariant],
    runs: dict[str, RunDir],
    out: Path,
    workers: int,
    console: Console,
) -> dict[tuple[str, int], TrainedPlanner]:
    """Every (variant, seed) planner, ``workers`` at a time in worker processes (each on one thread)."""
    tasks = [
        PlannerTask(
            v.spec.name,
            seed,
            str(runs[v.spec.name].root),
            str(planner_dir(out, v.spec.name, seed)),
            spec.planner.pipeline,
            planner_overrides(spec, seed),
        )
        for v in variants
        for seed in spec.planner.seeds
    ]
    done: dict[tuple[str, int], TrainedPlanner] = {}
    with progress_bar(console, "planners", len(tasks), unit="planners") as bar:

        def finished(task: PlannerTask, result: TrainedPlanner) -> None:
            done[(task.variant, task.seed)] = result
            verb = "trained" if result.built else "complete"
            bar.advance(1, f"{task.variant} seed {task.seed} {verb} ({result.wall_time_s:,.0f} s)")

        with LocalExecutor(workers) as executor:
            executor.run(train_one, tasks, finished)
    return done


def evaluate(
    spec: ExperimentSpec, worlds: str, planners: list[str], out: Path, workers: int, console: Console
) -> tuple[EvaluationSummary, str]:
    """One evaluation folder of ``planners`` on the spec's worlds; its summary and fingerprint."""
    done = evaluate_folder(
        planners,
        str(out),
        worlds=worlds,
        trials=spec.evaluation.trials,
        seed=spec.evaluation.seed,
        safety=spec.evaluation.safety,
        workers=workers,
        console=console,
    )
    return done.summary, done.manifest.fingerprint
