"""The entry point: evaluate planners in worlds, in parallel, and write the results.

Episodes are cut into tasks of ``episodes_per_task`` lockstep episodes per planner (world-major,
then trial) however many workers there are, and each task's numbers depend on its episodes only,
so the files are the same on one core or many. Trial start times come from
``SeedSequence([seed, world, trial])``: the obstacles stand at a random time of their loops when
the robot starts, redrawn while one is within ``start_clearance_m`` of the footprint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.dynabarn import DynabarnConfig, generate_worlds
from lfhcp_data.evaluate.episode import EpisodeResult, EpisodeSpec, run_episodes
from lfhcp_data.evaluate.planners import PlannerSpec, open_planner, planner_spec
from lfhcp_data.evaluate.results import PlannerResults, summarise, write_results
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.evaluate.worlds import World, WorldsFile, read_worlds
from lfhcp_data.executors import Executor, LocalExecutor
from lfhcp_data.kernels.sim.footprint import box_circle_gaps
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.location import StorePath

DYNABARN_LIKE = "dynabarn-like"
OFFSET_TRIES = 100


@dataclass(frozen=True)
class EpisodeTask:
    """A parallel task: one planner over a fixed chunk of episodes (picklable)."""

    planner_index: int
    planner: PlannerSpec
    episodes: tuple[EpisodeSpec, ...]
    settings: EvaluationSettings


def run_task(task: EpisodeTask) -> list[EpisodeResult]:
    """Run one task's episodes in lockstep (module level, so worker processes can call it)."""
    with open_planner(task.planner, task.settings) as planner:
        return run_episodes(task.episodes, planner, task.settings)


def load_worlds(worlds: str, seed: int) -> WorldsFile:
    """``dynabarn-like`` (generated with ``seed``) or the worlds file at that path."""
    if worlds == DYNABARN_LIKE:
        return generate_worlds(DynabarnConfig(seed=seed))
    return read_worlds(Path(worlds))


def trial_offsets(
    world: World, world_index: int, trials: int, seed: int, settings: EvaluationSettings
) -> list[float]:
    """Start times (s) of the obstacles for each trial of a world (see the module notes); when no
    draw of ``OFFSET_TRIES`` is clear, the clearest one."""
    pose = np.array([[world.start.x, world.start.y, world.start.yaw]])
    tracks, radii = world.tracks(), world.radii()
    offsets = []
    for trial in range(trials):
        rng = np.random.default_rng([seed, world_index, trial])
        best, best_gap = 0.0, -np.inf
        for _ in range(OFFSET_TRIES):
            offset = (
                float(rng.uniform(0.0, settings.trial_offset_max_s))
                if settings.trial_offset_max_s > 0
                else 0.0
            )
            gap = np.inf
            if len(tracks):
                centres = tracks.positions(offset)[None]
                gap = float(
                    box_circle_gaps(
                        pose, settings.footprint_length / 2, settings.footprint_width / 2, centres, radii
                    ).min()
                )
            if gap > best_gap:
                best, best_gap = offset, gap
            if gap >= settings.start_clearance_m:
                break
        offsets.append(best)
    return offsets


def evaluate(
    planners: Sequence[str],
    worlds: str,
    out: StorePath,
    *,
    trials: int = 2,
    seed: int = 0,
    safety: bool = True,
    workers: int = 1,
    executor: Executor | None = None,
    console: Console | None = None,
    settings: EvaluationSettings | None = None,
    planner_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> EvaluationSummary:
    """Evaluate each planner (a registered name such as ``straight`` or ``dwa``, an import path
    ``package.module:factory``, or a planner folder) over ``trials`` trials of every world
    (``dynabarn-like`` or a worlds JSON file) and write the results into ``out``.

    ``safety`` switches the learned planners' safety check; ``planner_options`` (planner -> keyword
    options of its factory); ``executor`` (default a local pool of ``workers`` processes, closed at
    the end) runs the tasks; ``console`` shows a progress bar. Bad arguments and bad worlds files
    raise InputError naming the argument or the file and field.
    """
    settings = settings or EvaluationSettings()
    check_trials(trials)
    specs = planner_specs(planners, safety, planner_options)
    return run_evaluation(
        specs,
        load_worlds(worlds, seed),
        out,
        trials=trials,
        seed=seed,
        workers=workers,
        executor=executor,
        console=console,
        settings=settings,
    )


def check_trials(trials: int) -> None:
    """Refuse fewer than one trial per world, before anything is loaded."""
    if trials < 1:
        raise InputError("evaluate", "trials", f"is {trials}", "give --trials 1 or more")


def planner_specs(
    planners: Sequence[str], safety: bool, planner_options: Mapping[str, Mapping[str, Any]] | None = None
) -> list[PlannerSpec]:
    """The checked spec of every planner, in order (see :func:`evaluate`)."""
    options = dict(planner_options or {})
    if not planners:
        raise InputError(
            "evaluate",
            "planners",
            "none given",
            "name at least one planner: straight, dwa, package.module:factory or a planner folder",
        )
    if len(set(planners)) != len(planners):
        raise InputError("evaluate", "planners", "a planner is named twice", "name each planner once")
    unknown = sorted(set(options) - set(planners))
    if unknown:
        raise InputError(
            "evaluate",
            "--planner-option",
            f"options for {', '.join(unknown)}, which is not evaluated",
            "name the planner as it is given",
        )
    return [planner_spec(name, safety=safety, options=options.get(name)) for name in planners]


def run_evaluation(
    specs: Sequence[PlannerSpec],
    worlds: WorldsFile,
    out: StorePath,
    *,
    trials: int,
    seed: int,
    workers: int = 1,
    executor: Executor | None = None,
    console: Console | None = None,
    settings: EvaluationSettings,
) -> EvaluationSummary:
    """:func:`evaluate` once its arguments are resolved: planner specs and the worlds themselves."""
    episodes = [
        EpisodeSpec(world, index, trial, offset)
        for index, world in enumerate(worlds.worlds)
        for trial, offset in enumerate(trial_offsets(world, index, trials, seed, settings))
    ]
    size = settings.episodes_per_task
    tasks = [
        EpisodeTask(p, spec, tuple(episodes[i : i + size]), settings)
        for p, spec in enumerate(specs)
        for i in range(0, len(episodes), size)
    ]
    if executor is None:
        with LocalExecutor(workers) as pool:
            done = _run_tasks(pool, tasks, console)
    else:
        done = _run_tasks(executor, tasks, console)
    results = [
        PlannerResults(spec, [done[(p, e.world_index, e.trial)] for e in episodes])
        for p, spec in enumerate(specs)
    ]
    summary = summarise(results, worlds, trials, seed)
    write_results(out, results, worlds, summary)
    return summary


def _run_tasks(
    pool: Executor, tasks: Sequence[EpisodeTask], console: Console | None
) -> dict[tuple[int, int, int], EpisodeResult]:
    """Every task's results by (planner index, world index, trial), with a progress bar on ``console``."""
    done: dict[tuple[int, int, int], EpisodeResult] = {}

    def collect(task: EpisodeTask, results: list[EpisodeResult]) -> None:
        for result in results:
            done[(task.planner_index, result.world_index, result.trial)] = result

    if console is None:
        pool.run(run_task, tasks, collect)
        return done
    with progress_bar(console, "evaluate", sum(len(t.episodes) for t in tasks), unit="episodes") as bar:

        def advance(task: EpisodeTask, results: list[EpisodeResult]) -> None:
            collect(task, results)
            bar.advance(len(results))

        pool.run(run_task, tasks, advance)
    return done
