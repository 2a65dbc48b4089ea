"""The entry point: evaluate planners in worlds, in parallel, and write the results.

Episodes are cut into tasks of ``episodes_per_task`` lockstep episodes per planner (world-major,
then trial) however many workers there are, and each task's numbers depend on its episodes only,
so the files are the same on one core or many. The tasks (:mod:`.task`, which draws each trial's
start time) are made as the executor takes them, under a progress bar shown first, and one pool
runs every planner's. Worlds whose robot starts in contact are refused before anything runs (see
:func:`check_starts`), and so are more than MAX_TRIALS trials per world.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from itertools import islice
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from lfhcp_data.errors import InputError
from lfhcp_data.evaluate.dynabarn import DynabarnConfig, generate_worlds
from lfhcp_data.evaluate.episode import EpisodeResult
from lfhcp_data.evaluate.main_guard import check_main_guard
from lfhcp_data.evaluate.planners import PlannerSpec, planner_spec
from lfhcp_data.evaluate.results import PlannerResults, summarise, write_results
from lfhcp_data.evaluate.settings import EvaluationSettings
from lfhcp_data.evaluate.summary import EvaluationSummary
from lfhcp_data.evaluate.task import EpisodeTask, run_task
from lfhcp_data.evaluate.worlds import WorldsFile, read_worlds
from lfhcp_data.executors import Executor, LocalExecutor
from lfhcp_data.kernels.sim.footprint import box_circle_gaps, box_wall_gaps
from lfhcp_data.kernels.sim.keyframes import peak_speeds
from lfhcp_data.progress import progress_bar
from lfhcp_data.store.location import StorePath

DYNABARN_LIKE = "dynabarn-like"
#: The most physics steps per control step a worlds file may need (simulated time grows with them).
MAX_PHYSICS_SUBSTEPS = 1000
#: Trials per world and planner (the paper: 2). Every episode's trajectory is held in memory until
#: the results are written, so the bound keeps an evaluation of many worlds within memory.
MAX_TRIALS = 100


def load_worlds(worlds: str, seed: int, settings: EvaluationSettings) -> WorldsFile:
    """``dynabarn-like`` (generated with ``seed``) or the worlds file at that path, its starts
    checked (:func:`check_starts`)."""
    resolved = (
        generate_worlds(DynabarnConfig(seed=seed)) if worlds == DYNABARN_LIKE else read_worlds(Path(worlds))
    )
    check_starts(resolved, worlds, settings)
    return resolved


def check_starts(worlds: WorldsFile, file: str, settings: EvaluationSettings) -> None:
    """Refuse (naming ``worlds[i].start`` of ``file``) a world whose robot starts in contact, which
    any planner would score as a collision at once: its footprint touches a wall, or an obstacle at
    every instant of the obstacle's loop. An obstacle stands on the segments between its keyframes,
    and the centres that touch the footprint (the box grown by the radius) form a convex set, so it
    touches the start throughout its loop exactly when it does at every keyframe. An obstacle that
    only passes through the start is left to the trials' start times, which are drawn clear of it."""
    half = (settings.footprint_length / 2, settings.footprint_width / 2)
    for i, world in enumerate(worlds.worlds):
        pose = np.array([[world.start.x, world.start.y, world.start.yaw]])
        walls = world.wall_boxes()
        touched = np.flatnonzero(box_wall_gaps(pose, *half, walls)[0] <= 0)
        if len(touched):
            raise InputError(
                file,
                f"worlds[{i}].start",
                f"the robot's footprint there touches walls[{touched[0]}]",
                "move the start, or the wall",
            )
        tracks = world.tracks()
        if not len(tracks):
            continue
        radius = np.repeat(world.radii(), np.diff(tracks.start))
        gaps = box_circle_gaps(pose, *half, tracks.points[None], radius[None])[0]
        always = np.flatnonzero(np.maximum.reduceat(gaps, tracks.start[:-1]) <= 0)
        if len(always):
            raise InputError(
                file,
                f"worlds[{i}].start",
                f"the robot's footprint there touches obstacles[{always[0]}] throughout its loop",
                "move the start, or that obstacle's keyframes",
            )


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
        load_worlds(worlds, seed, settings),
        out,
        trials=trials,
        seed=seed,
        workers=workers,
        executor=executor,
        console=console,
        settings=settings,
    )


def check_trials(trials: int) -> None:
    """Refuse fewer than one or more than MAX_TRIALS trials per world, before anything is loaded."""
    if not 1 <= trials <= MAX_TRIALS:
        raise InputError(
            "evaluate", "trials", f"is {trials:,}", f"give --trials from 1 to {MAX_TRIALS} (the paper: 2)"
        )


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
    settings = simulated(worlds, settings)
    tasks = episode_tasks(specs, worlds, trials, seed, settings)
    with _progress(console, len(specs) * len(worlds.worlds) * trials) as advance:
        if executor is None:
            try:
                with LocalExecutor(workers) as pool:
                    done = _run_tasks(pool, tasks, advance)
            except BrokenProcessPool:
                check_main_guard()  # a script without the __main__ guard: say so, else the error stands
                raise
        else:
            done = _run_tasks(executor, tasks, advance)
    results = [
        PlannerResults(spec, [done[(p, w, t)] for w in range(len(worlds.worlds)) for t in range(trials)])
        for p, spec in enumerate(specs)
    ]
    summary = summarise(results, worlds, trials, seed, settings)
    write_results(out, results, worlds, summary)
    return summary


def simulated(worlds: WorldsFile, settings: EvaluationSettings) -> EvaluationSettings:
    """``settings`` with the physics steps per control step the worlds need (the same for every
    episode, so a result never depends on which episodes share a task): enough that the robot and
    the fastest obstacle of any world close at most ``contact_step_m`` between two contact checks.
    Worlds whose obstacles would need more than MAX_PHYSICS_SUBSTEPS are refused."""
    peaks = [(float(peak_speeds(w.tracks()).max(initial=0.0)), i) for i, w in enumerate(worlds.worlds)]
    fastest, where = max(peaks, default=(0.0, 0))
    substeps = settings.physics_substeps(fastest)
    if substeps > MAX_PHYSICS_SUBSTEPS:
        raise InputError(
            worlds.source,
            f"worlds[{where}].obstacles",
            f"an obstacle peaks at {fastest:,.1f} m/s, which would take "
            f"{substeps:,} contact checks per control step (at most {MAX_PHYSICS_SUBSTEPS:,})",
            "slow the obstacle down (spread its keyframes in time), or raise --sim contact_step_m",
        )
    return settings.model_copy(update={"substeps": substeps})


def episode_tasks(
    specs: Sequence[PlannerSpec], worlds: WorldsFile, trials: int, seed: int, settings: EvaluationSettings
) -> Iterator[EpisodeTask]:
    """Every planner's tasks, made one by one as they are taken: chunks of ``episodes_per_task``
    episodes in world-major, then trial, order."""
    for p, spec in enumerate(specs):
        episodes = ((world, w, t) for w, world in enumerate(worlds.worlds) for t in range(trials))
        while chunk := tuple(islice(episodes, settings.episodes_per_task)):
            yield EpisodeTask(p, spec, chunk, seed, settings)


@contextmanager
def _progress(console: Console | None, total: int) -> Iterator[Callable[[int], object]]:
    """A function that counts finished episodes on a progress bar on ``console`` (none without one)."""
    if console is None:
        yield lambda n: None
        return
    with progress_bar(console, "evaluate", total, unit="episodes") as bar:
        yield bar.advance


def _run_tasks(
    pool: Executor, tasks: Iterator[EpisodeTask], advance: Callable[[int], object]
) -> dict[tuple[int, int, int], EpisodeResult]:
    """Every task's results by (planner index, world index, trial), counted by ``advance``."""
    done: dict[tuple[int, int, int], EpisodeResult] = {}

    def collect(task: EpisodeTask, results: list[EpisodeResult]) -> None:
        for result in results:
            done[(task.planner_index, result.world_index, result.trial)] = result
        advance(len(results))

    pool.run(run_task, tasks, collect)
    return done
